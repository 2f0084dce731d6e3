find_package(GTest REQUIRED)
include(GoogleTest)

# rbcflow_test(NAME LABEL SOURCES...): one GoogleTest executable, its tests labelled LABEL.
function(rbcflow_test name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rbcflow_app GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE RBCFLOW_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

rbcflow_test(test_lattice unit lattice/test_d3q15.cpp)
rbcflow_test(test_fluid_unit unit fluid/test_phase_field.cpp fluid/test_analytic.cpp)
rbcflow_test(test_fluid_numerics numerics fluid/test_poiseuille.cpp fluid/test_two_layer.cpp
             fluid/test_stability.cpp)
rbcflow_test(test_io unit io/test_case.cpp io/test_output.cpp)
rbcflow_test(test_app unit app/test_cli.cpp)

# The real executable: exit codes as a user's script sees them.
add_test(NAME cli.version COMMAND rbcflow --version)
add_test(NAME cli.bad_case_exit_2
         COMMAND sh -c "$<TARGET_FILE:rbcflow> check ${CMAKE_CURRENT_SOURCE_DIR}/app/bad-unknown-key.toml; test $? -eq 2")
add_test(NAME cli.check_first_case COMMAND rbcflow check ${CMAKE_SOURCE_DIR}/cases/channel.toml)
set_tests_properties(cli.version cli.bad_case_exit_2 cli.check_first_case PROPERTIES LABELS unit)

# The viscosity bound of fluid/stability.hpp against the von Neumann analysis that found it.
find_program(DEBIAN_PYTHON /usr/bin/python3)
if(DEBIAN_PYTHON)
  add_test(NAME fluid.viscosity_bound_von_neumann
           COMMAND ${DEBIAN_PYTHON} ${CMAKE_SOURCE_DIR}/scripts/von_neumann.py --n 12 --expect 0.7285)
  set_tests_properties(fluid.viscosity_bound_von_neumann PROPERTIES LABELS numerics)
endif()
