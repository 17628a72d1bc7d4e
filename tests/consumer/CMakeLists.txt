# A program outside the bvhfit tree built against an installed bvhfit (tests/install_test.cpp):
#   cmake -S tests/consumer -B B -DCMAKE_PREFIX_PATH=P && cmake --build B
cmake_minimum_required(VERSION 3.18)
project(bvhfit_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(bvhfit 0.1 REQUIRED)
add_executable(bvhfit_consumer consumer.cpp)
target_link_libraries(bvhfit_consumer PRIVATE bvhfit::bvhfit)
