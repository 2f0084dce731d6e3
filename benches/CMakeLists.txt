add_executable(bench_fluid bench_fluid.cpp)
target_link_libraries(bench_fluid PRIVATE rbcflow_fluid benchmark::benchmark)
