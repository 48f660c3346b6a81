# A CMake project that uses an installed oc (oc-capi/install.sh): the C RTI loop linked
# statically (oc::static), the C++ controller node against the shared library (oc::oc).
#
#   cargo build --release -p oc-capi-lib && oc-capi/install.sh --prefix ~/.local
#   cmake -S oc-capi/examples/cmake -B build -DCMAKE_PREFIX_PATH=~/.local && cmake --build build
#   build/rti_figure_eight 200 && build/mpc_node 200
#
# In a ROS 2 package the same two lines, find_package and target_link_libraries, go into its
# CMakeLists.txt.
cmake_minimum_required(VERSION 3.16)
project(oc_consumer C CXX)

find_package(oc 0.1 REQUIRED)

add_executable(rti_figure_eight ../c/rti_figure_eight.c)
set_property(TARGET rti_figure_eight PROPERTY C_STANDARD 99)
target_link_libraries(rti_figure_eight PRIVATE oc::static)

add_executable(mpc_node ../cpp/mpc_node.cpp)
set_property(TARGET mpc_node PROPERTY CXX_STANDARD 17)
target_link_libraries(mpc_node PRIVATE oc::oc)
