add_executable(bench_fluid bench_fluid.cpp)
target_link_libraries(bench_fluid PRIVATE rbcflow_fluid benchmark::benchmark)
add_executable(bench_membrane bench_membrane.cpp)
target_link_libraries(bench_membrane PRIVATE rbcflow_membrane benchmark::benchmark)
