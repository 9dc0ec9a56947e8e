# A program that uses libwm as an installed package, and nothing else of this repository.
cmake_minimum_required(VERSION 3.20)
project(wm_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(wm 0.1 CONFIG REQUIRED)
add_executable(mark_and_detect mark_and_detect.cpp)
target_link_libraries(mark_and_detect PRIVATE wm::wm)
