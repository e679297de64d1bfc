# BehaviorTree.CPP conformance harness for person-search trees (see main.cpp). Built by
# crates/cli/tests/btcpp_cpp.rs against a BehaviorTree.CPP 4 install given with
# -DCMAKE_PREFIX_PATH=<install prefix>.
cmake_minimum_required(VERSION 3.16)
project(person_search_btcpp_harness CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# The static BehaviorTree.CPP package links Threads::Threads without finding it.
find_package(Threads REQUIRED)
find_package(behaviortree_cpp REQUIRED)

add_executable(btcpp_harness main.cpp)
target_link_libraries(btcpp_harness PRIVATE BT::behaviortree_cpp)
target_compile_options(btcpp_harness PRIVATE -Wall -Wextra)
