find_package(GTest REQUIRED)
include(GoogleTest)
# Debian's Python with numpy for the tests that compare runs or check an analysis in Python
# (README). Found before its first use: a test under if(DEBIAN_PYTHON) above the search was
# left out of every first configure, CI's included (app.similarity_factor_20_is_sound).
find_program(DEBIAN_PYTHON /usr/bin/python3)
if(NOT DEBIAN_PYTHON)
  message(WARNING "/usr/bin/python3 not found: the tests that need it are left out")
endif()

# rbcflow_test(NAME LABEL SOURCES...): one GoogleTest executable, its tests labelled LABEL.
function(rbcflow_test name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rbcflow_app GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE RBCFLOW_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

rbcflow_test(test_lattice unit lattice/test_d3q15.cpp lattice/test_slab.cpp)
rbcflow_test(test_fluid_unit unit fluid/test_phase_field.cpp fluid/test_analytic.cpp
             fluid/test_fields.cpp
             fluid/test_walls.cpp fluid/test_tiles.cpp fluid/test_rounding.cpp)
rbcflow_test(test_fluid_numerics numerics fluid/test_poiseuille.cpp fluid/test_two_layer.cpp
             fluid/test_stability.cpp)
rbcflow_test(test_pipe_flow numerics fluid/test_pipe_flow.cpp)
rbcflow_test(test_geometry unit geometry/test_pipe.cpp)
rbcflow_test(test_ibm unit ibm/test_kernels.cpp)
rbcflow_test(test_io unit io/test_case.cpp io/test_output.cpp io/test_vtp.cpp io/test_checkpoint.cpp)
rbcflow_test(test_app unit app/test_cli.cpp app/test_mesh_cli.cpp perf/test_machine.cpp)
rbcflow_test(test_cell_runs numerics app/test_cell_runs.cpp)
rbcflow_test(test_kernel unit app/test_kernel.cpp)
rbcflow_test(test_allocation unit app/test_allocation.cpp)
rbcflow_test(test_membrane unit membrane/test_mesh.cpp membrane/test_shape.cpp
             membrane/test_energy.cpp membrane/test_winding.cpp)
rbcflow_test(test_coupling unit coupling/test_coupling.cpp)
rbcflow_test(test_membrane_numerics numerics membrane/test_relaxation.cpp)

# The real executable: exit codes as a user's script sees them.
add_test(NAME cli.version COMMAND rbcflow --version)
add_test(NAME cli.bad_case_exit_2
         COMMAND sh -c "$<TARGET_FILE:rbcflow> check ${CMAKE_CURRENT_SOURCE_DIR}/app/bad-unknown-key.toml; test $? -eq 2")
add_test(NAME cli.check_first_case COMMAND rbcflow check ${CMAKE_SOURCE_DIR}/cases/channel.toml)
# The built-in default case is valid and says what it is.
add_test(NAME cli.check_builtin_default COMMAND rbcflow check)
set_tests_properties(cli.check_builtin_default PROPERTIES LABELS numerics
                     PASS_REGULAR_EXPRESSION "similarity scaling x20")
add_test(NAME cli.mesh_biconcave COMMAND rbcflow mesh --shape biconcave --diameter 22 --subdivisions 3)
set_tests_properties(cli.mesh_biconcave PROPERTIES PASS_REGULAR_EXPRESSION "\"vertices\":258,")
add_test(NAME cli.mesh_bad_shape_exit_2
         COMMAND sh -c "$<TARGET_FILE:rbcflow> mesh --shape cube --diameter 1 --subdivisions 1; test $? -eq 2")
set_tests_properties(cli.version cli.bad_case_exit_2 cli.check_first_case cli.mesh_biconcave
                     cli.mesh_bad_shape_exit_2 PROPERTIES LABELS unit)
# rbcflow bench on a small box: the table and the JSON line last; a bad size is bad input. The
# wall forcing runs slower than its bound (its loads at the rate of loads: a fraction of 0.x on a
# quiet machine), and so do the cell and its membrane forces (their flops or loads, of the
# threads each part runs on): a count or a probe wrong by a large factor would put it above 2. (1.05
# seen with a build running beside the tests, which slowed the probe by half; not checked under
# the sanitizers, whose checks on every load slow the probe more than the kernels.)
add_test(NAME cli.bench_small COMMAND rbcflow bench --size 32,24,24 --steps 2 --threads 1)
if(RBCFLOW_SANITIZE)
  set(bench_walls_fraction "[0-9.e+-]+")
else()
  set(bench_walls_fraction "[01]\\.[0-9]+")
endif()
set_tests_properties(cli.bench_small PROPERTIES LABELS unit
                     PASS_REGULAR_EXPRESSION "\"cell_stencil_builds\":[0-9]+,.*\"fraction_of_bound_cells\":${bench_walls_fraction},\"fraction_of_bound_fluid\":[0-9.e+-]+,\"fraction_of_bound_membrane\":${bench_walls_fraction},\"fraction_of_bound_walls\":${bench_walls_fraction},\"fraction_of_streams_fluid\":[0-9.]*[1-9][0-9.e+-]*,.*\"loads_per_ns\":[0-9.e+-]+,.*\"mlups_fluid\":[0-9.e+]+,.*\"mlups_total\":[0-9.e+]+,.*\"ms_cell_forces\":[0-9.]*[1-9][0-9.e+-]*,\"ms_cell_interpolation\":[0-9.]*[1-9][0-9.e+-]*,\"ms_cell_move\":[0-9.]*[1-9][0-9.e+-]*,\"ms_cell_spread\":[0-9.]*[1-9][0-9.e+-]*,\"ms_cell_stencil\":[0-9.]*[1-9][0-9.e+-]*,\"ms_cells\":[0-9.]*[1-9][0-9.e+-]*,.*\"ms_streams_collide\":[0-9.]*[1-9][0-9.e+-]*,\"ms_streams_derivatives\":[0-9.]*[1-9][0-9.e+-]*,\"ms_streams_viscous\":[0-9.]*[1-9][0-9.e+-]*,.*\"ms_walls_correction\":[0-9.]*[1-9][0-9.e+-]*,\"ms_walls_interpolation\":[0-9.]*[1-9][0-9.e+-]*,\"ms_walls_iterations\":[0-9.]*[1-9][0-9.e+-]*,.*\"statistic\":\"median of the steps\".*\"threads\":1")
# On 2 threads it also times the fluid step on 1 and 2 threads in turn (item 5's scaling); the
# cell's bound there has its forces and its stencil side by side.
add_test(NAME cli.bench_two_threads COMMAND rbcflow bench --size 32,24,24 --steps 2 --threads 2)
set_tests_properties(cli.bench_two_threads PROPERTIES LABELS unit
                     PASS_REGULAR_EXPRESSION "threads: the fluid step on 1 and 2 threads in turn, 2 pairs: [0-9.]+x .*its passes \\(medians\\): derivatives [0-9.]+x, viscous force [0-9.]+x, collide and stream [0-9.]+x\n.*\"fraction_of_bound_cells\":${bench_walls_fraction},.*\"speedup_fluid_threads\":[0-9.]*[1-9][0-9.e+-]*,\"speedup_threads_collide\":[0-9.]*[1-9][0-9.e+-]*,\"speedup_threads_derivatives\":[0-9.]*[1-9][0-9.e+-]*,\"speedup_threads_viscous\":[0-9.]*[1-9][0-9.e+-]*,.*\"threads\":2")
add_test(NAME cli.bench_bad_size_exit_2
         COMMAND sh -c "$<TARGET_FILE:rbcflow> bench --size 32,24; test $? -eq 2")
set_tests_properties(cli.bench_bad_size_exit_2 PROPERTIES LABELS unit)
# rbcflow sweep end to end: parallel runs, a failed run reported and the others kept, sweep.csv,
# skipping what is done, a bad value refused before anything is written.
add_test(NAME cli.sweep_runs_reports_and_skips
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/app/sweep-check.sh $<TARGET_FILE:rbcflow>
                 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/split-cell.toml ${CMAKE_CURRENT_BINARY_DIR}/sweep)
set_tests_properties(cli.sweep_runs_reports_and_skips PROPERTIES LABELS unit)
# Similarity scaling is sound (model.md §7): the small pipe with a cell at a 20 x smaller drive
# (Re of the cell 0.026), run to t* = 0.6 as it is and with similarity factor 20 (Re 0.52, the
# capillary number kept): Gamma(t*) and u/U_max(t*) within 2 % from t* = 0.3 on.
if(DEBIAN_PYTHON)
  set(sim_case ${CMAKE_CURRENT_SOURCE_DIR}/mpi/split-cell.toml)
  set(sim_out ${CMAKE_CURRENT_BINARY_DIR}/similarity)
  add_test(NAME app.similarity_factor_20_is_sound
           COMMAND sh -c "$<TARGET_FILE:rbcflow> run ${sim_case} --quiet --threads 1 --out ${sim_out}/s1 --steps 9600 --set fluid.pressure_drop=1e-4 --set run.output_every=1600 --set run.snapshot_every=0 && $<TARGET_FILE:rbcflow> run ${sim_case} --quiet --threads 1 --out ${sim_out}/s20 --steps 480 --set fluid.pressure_drop=1e-4 --set similarity.factor=20 --set run.output_every=80 --set run.snapshot_every=0 && ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/app/compare_similarity.py ${sim_out}/s1 ${sim_out}/s20 --tol 0.02 --from 0.3")
  set_tests_properties(app.similarity_factor_20_is_sound PROPERTIES LABELS numerics)
endif()
# The membrane stays a pure mesh-and-energy library (docs/style.md): no lattice or fluid headers.
add_test(NAME membrane.includes_no_lattice_or_fluid_header
         COMMAND sh -c "! grep -rnE '#include [<\"](lattice|fluid|ibm|geometry|io|app)/' ${CMAKE_SOURCE_DIR}/src/membrane")
set_tests_properties(membrane.includes_no_lattice_or_fluid_header PROPERTIES LABELS unit)

# The viscosity bound of fluid/stability.hpp against the von Neumann analysis that found it.
if(DEBIAN_PYTHON)
  add_test(NAME fluid.viscosity_bound_von_neumann
           COMMAND ${DEBIAN_PYTHON} ${CMAKE_SOURCE_DIR}/scripts/von_neumann.py --n 12 --expect 0.7285)
  add_test(NAME fluid.flux_correction_bound_von_neumann
           COMMAND ${DEBIAN_PYTHON} ${CMAKE_SOURCE_DIR}/scripts/von_neumann.py --n 12 --rest-trace 0.25 --expect-lower 0.083333)
  add_test(NAME fluid.flux_correction_bulk_viscosity_von_neumann
           COMMAND ${DEBIAN_PYTHON} ${CMAKE_SOURCE_DIR}/scripts/von_neumann.py --n 12 --rest-trace 0.25 --bulk-rule --expect-lower 0.001)
  set_tests_properties(fluid.viscosity_bound_von_neumann fluid.flux_correction_bound_von_neumann
                       fluid.flux_correction_bulk_viscosity_von_neumann PROPERTIES LABELS numerics)
  # The .vtp of `rbcflow mesh` read back independently (Python) and rendered, as for the docs.
  add_test(NAME membrane.plot_mesh_script
           COMMAND ${DEBIAN_PYTHON} ${CMAKE_SOURCE_DIR}/scripts/plot_mesh.py --rbcflow
                   $<TARGET_FILE:rbcflow> --out ${CMAKE_CURRENT_BINARY_DIR}/biconcave-n3.png)
  set_tests_properties(membrane.plot_mesh_script PROPERTIES LABELS unit)
  # A small cell run drawn by the script of the README's default-case figure.
  add_test(NAME app.plot_cell_script
           COMMAND sh -c "$<TARGET_FILE:rbcflow> run ${CMAKE_CURRENT_SOURCE_DIR}/app/small-cell.toml --quiet --threads 1 --out ${CMAKE_CURRENT_BINARY_DIR}/small-cell && ${DEBIAN_PYTHON} ${CMAKE_SOURCE_DIR}/scripts/plot_cell.py ${CMAKE_CURRENT_BINARY_DIR}/small-cell --out ${CMAKE_CURRENT_BINARY_DIR}/small-cell.png && test -s ${CMAKE_CURRENT_BINARY_DIR}/small-cell.png")
  set_tests_properties(app.plot_cell_script PROPERTIES LABELS numerics)
endif()

# Every shipped case is valid (check also times a few steps of it).
foreach(case channel two-layer-channel straight-circular-pipe constricted-circular-pipe
        constricted-square-pipe paper-validation-straight-pipe paper-constricted-circular
        paper-constricted-square half-constricted-circular straight-pipe-0.8)
  add_test(NAME cli.check_case.${case} COMMAND rbcflow check ${CMAKE_SOURCE_DIR}/cases/${case}.toml)
  set_tests_properties(cli.check_case.${case} PROPERTIES LABELS numerics)
endforeach()

# The box split over MPI ranks (slabs along x): 1, 2 and 3 ranks give the same timeseries.csv
# to 1e-12 relative (1e-6 in single precision), on a constricted pipe whose cell lies across the
# slab boundaries; a checkpoint of one rank count continues on another; the image is one data
# set of the whole box.
if(RBCFLOW_HAVE_MPI AND DEBIAN_PYTHON)
  set(split_case ${CMAKE_CURRENT_SOURCE_DIR}/mpi/split-cell.toml)
  # Single precision (RBCFLOW_SINGLE): a slab's sums end in float at other nodes than the whole
  # box's, up to 2.4e-8 relative measured; 1e-12 in double.
  if(RBCFLOW_SINGLE)
    set(mpi_rtol 1e-6)
  else()
    set(mpi_rtol 1e-12)
  endif()
  set(compare "${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mpi/compare_series.py --rtol ${mpi_rtol}")
  set(mpi_out ${CMAKE_CURRENT_BINARY_DIR}/mpi)
  # As root OpenMPI needs both variables; --oversubscribe: more ranks than this machine's cores.
  set(mpirun "${MPIEXEC_EXECUTABLE} --oversubscribe")
  set(mpi_env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1)
  add_test(NAME mpi.one_process
           COMMAND rbcflow run ${split_case} --quiet --threads 1 --out ${mpi_out}/one)
  set_tests_properties(mpi.one_process PROPERTIES FIXTURES_SETUP mpi_one)
  # 6 ranks: slabs of 4 planes, one of them inside the constriction, where a ghost plane carries
  # flow in rows whose own planes are all dead (collide must compute its populations there).
  foreach(ranks 1 2 3 6)
    add_test(NAME mpi.ranks_${ranks}_same_timeseries
             COMMAND sh -c "${mpirun} -np ${ranks} $<TARGET_FILE:rbcflow> run ${split_case} --quiet --threads 1 --out ${mpi_out}/ranks${ranks} && ${compare} ${mpi_out}/one/timeseries.csv ${mpi_out}/ranks${ranks}/timeseries.csv --min-rows 6")
    set_tests_properties(mpi.ranks_${ranks}_same_timeseries PROPERTIES FIXTURES_REQUIRED mpi_one
                         FIXTURES_SETUP mpi_ranks_${ranks})
  endforeach()
  # The image of 2 ranks spans the whole box (24 x 18 x 18), as one process's does.
  add_test(NAME mpi.ranks_2_image_is_whole_box
           COMMAND grep -c "WholeExtent=\"0 23 0 17 0 17\"" ${mpi_out}/ranks2/fluid_00000100.vti)
  set_tests_properties(mpi.ranks_2_image_is_whole_box PROPERTIES FIXTURES_REQUIRED mpi_ranks_2)
  # Checkpoints across rank counts: 2 ranks to step 60, then 1 process to 100; 1 process to 60,
  # then 3 ranks to 100.
  add_test(NAME mpi.restart_2_ranks_on_1
           COMMAND sh -c "rm -rf ${mpi_out}/r21 && ${mpirun} -np 2 $<TARGET_FILE:rbcflow> run ${split_case} --quiet --threads 1 --steps 60 --out ${mpi_out}/r21 && $<TARGET_FILE:rbcflow> run --restart ${mpi_out}/r21/checkpoint.bin --out ${mpi_out}/r21 --quiet --threads 1 --steps 100 && ${compare} ${mpi_out}/one/timeseries.csv ${mpi_out}/r21/timeseries.csv --min-rows 6")
  add_test(NAME mpi.restart_1_on_3_ranks
           COMMAND sh -c "rm -rf ${mpi_out}/r13 && $<TARGET_FILE:rbcflow> run ${split_case} --quiet --threads 1 --steps 60 --out ${mpi_out}/r13 && ${mpirun} -np 3 $<TARGET_FILE:rbcflow> run --restart ${mpi_out}/r13/checkpoint.bin --out ${mpi_out}/r13 --quiet --threads 1 --steps 100 && ${compare} ${mpi_out}/one/timeseries.csv ${mpi_out}/r13/timeseries.csv --min-rows 6")
  set_tests_properties(mpi.restart_2_ranks_on_1 mpi.restart_1_on_3_ranks PROPERTIES
                       FIXTURES_REQUIRED mpi_one)
  # A checkpoint continued on 2 ranks into another folder: the rows up to it come from the
  # series beside it, so that the new folder's series is the whole run's.
  add_test(NAME mpi.restart_on_2_ranks_into_another_folder
           COMMAND sh -c "rm -rf ${mpi_out}/r12a ${mpi_out}/r12b && $<TARGET_FILE:rbcflow> run ${split_case} --quiet --threads 1 --steps 60 --out ${mpi_out}/r12a && ${mpirun} -np 2 $<TARGET_FILE:rbcflow> run --restart ${mpi_out}/r12a/checkpoint.bin --out ${mpi_out}/r12b --quiet --threads 1 --steps 100 && ${compare} ${mpi_out}/one/timeseries.csv ${mpi_out}/r12b/timeseries.csv --min-rows 6")
  set_tests_properties(mpi.restart_on_2_ranks_into_another_folder PROPERTIES
                       FIXTURES_REQUIRED mpi_one)
  # What a split box cannot do is bad input, said once (rank 0), exit 2. (With a pass regular
  # expression CTest ignores the exit code: the echo's rc=N:end says it.)
  add_test(NAME mpi.flux_correction_refused_exit_2
           COMMAND sh -c "${mpirun} -np 2 $<TARGET_FILE:rbcflow> run ${split_case} --quiet --steps 2 --set pipe.flux_correction=true --out ${mpi_out}/refused; echo rc=$?:end")
  set_tests_properties(mpi.flux_correction_refused_exit_2 PROPERTIES
                       PASS_REGULAR_EXPRESSION "pipe.flux_correction = true: allowed only on one rank.*rc=2:end")
  # Rank 0's writes that fail alone (here an output folder it cannot make) stop every rank,
  # exit 1: the other ranks did not wait for it in the first step's exchange (they hung until
  # killed before).
  add_test(NAME mpi.unwritable_output_stops_every_rank_exit_1
           COMMAND sh -c "mkdir -p ${mpi_out} && touch ${mpi_out}/a-file && ${mpirun} -np 2 $<TARGET_FILE:rbcflow> run ${split_case} --quiet --threads 1 --steps 20 --out ${mpi_out}/a-file/out; echo rc=$?:end")
  set_tests_properties(mpi.unwritable_output_stops_every_rank_exit_1 PROPERTIES TIMEOUT 60
                       PASS_REGULAR_EXPRESSION "cannot create output directory.*rc=1:end")
  # A sweep's runs are processes of their own, a bench times one: on more than one rank both
  # are refused, exit 2. Under mpirun -np 1 a sweep runs, its runs started without the
  # launcher's variables (with them each run failed in MPI_Init and the sweep hung).
  foreach(cmd sweep bench)
    if(cmd STREQUAL sweep)
      set(args "${split_case} --param fluid.pressure_drop=1e-4,2e-4 --set run.steps=10 --out ${mpi_out}/sweep2")
    else()
      set(args "--size 16,24,24 --steps 1")
    endif()
    add_test(NAME mpi.${cmd}_refused_on_2_ranks_exit_2
             COMMAND sh -c "${mpirun} -np 2 $<TARGET_FILE:rbcflow> ${cmd} ${args}; echo rc=$?:end")
    set_tests_properties(mpi.${cmd}_refused_on_2_ranks_exit_2 PROPERTIES TIMEOUT 60
                         PASS_REGULAR_EXPRESSION "${cmd} under mpirun with 2 ranks: allowed only on one rank.*rc=2:end")
  endforeach()
  # rbcflow mesh under mpirun: rank 0 alone writes the file. When every rank wrote it through
  # the same temporary file about one run in two on 4 ranks ended with exit 2 (a rank's rename
  # found the temporary gone); 6 runs in a row then all pass only by chance 1 time in 64.
  add_test(NAME mpi.mesh_on_4_ranks_writes_one_file_exit_0
           COMMAND sh -c "mkdir -p ${mpi_out} && rm -f ${mpi_out}/mesh.vtp* && for i in 1 2 3 4 5 6; do ${mpirun} -np 4 $<TARGET_FILE:rbcflow> mesh --shape biconcave --diameter 22 --subdivisions 6 --out ${mpi_out}/mesh.vtp > /dev/null || exit 1; done; ls ${mpi_out} | grep -c 'mesh.vtp' ; echo rc=$?:end")
  set_tests_properties(mpi.mesh_on_4_ranks_writes_one_file_exit_0 PROPERTIES TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "(^|\n)1\nrc=0:end")
  add_test(NAME mpi.sweep_under_mpirun_on_1_rank_runs
           COMMAND sh -c "rm -rf ${mpi_out}/sweep1 && ${mpirun} -np 1 $<TARGET_FILE:rbcflow> sweep ${split_case} --param fluid.pressure_drop=1e-4,2e-4 --set run.steps=10 --out ${mpi_out}/sweep1; echo rc=$?:end")
  set_tests_properties(mpi.sweep_under_mpirun_on_1_rank_runs PROPERTIES TIMEOUT 60
                       PASS_REGULAR_EXPRESSION "2 completed, 0 failed.*rc=0:end")
  get_property(mpi_tests DIRECTORY PROPERTY TESTS)
  list(FILTER mpi_tests INCLUDE REGEX "^mpi\\.")
  set_tests_properties(${mpi_tests} PROPERTIES LABELS mpi ENVIRONMENT "${mpi_env}")
endif()
