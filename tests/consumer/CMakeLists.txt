# A downstream project: finds an installed gdem (or adds its source tree) and extends it
# with a contact law of its own, without editing gdem.
cmake_minimum_required(VERSION 3.25)
project(gdem_consumer LANGUAGES CXX)
set(GDEM_SOURCE_DIR "" CACHE PATH "use add_subdirectory on this gdem tree instead of find_package")
if(GDEM_SOURCE_DIR)
  add_subdirectory(${GDEM_SOURCE_DIR} gdem)
else()
  find_package(gdem CONFIG REQUIRED)
endif()
add_executable(cohesive cohesive.cpp)
target_link_libraries(cohesive PRIVATE gdem::gdem)
