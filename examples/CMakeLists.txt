add_executable(gdem-demo gdem_demo.cpp)
target_link_libraries(gdem-demo PRIVATE gdem::gdem)
gdem_warnings(gdem-demo)

add_executable(gdem-run gdem_run.cpp)
target_link_libraries(gdem-run PRIVATE gdem::gdem)
gdem_warnings(gdem-run)
