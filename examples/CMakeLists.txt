add_executable(gdem-demo gdem_demo.cpp)
target_link_libraries(gdem-demo PRIVATE gdem::gdem)
gdem_warnings(gdem-demo)
