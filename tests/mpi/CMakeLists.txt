# Runs across processes under mpirun, compared with a run in one process (same_results.sh), and
# the ways such a run must fail (faults.sh). Only in a build with MPI.
if(NOT UAVWARP_MPI)
  return()
endif()
# Open MPI is not built with ThreadSanitizer, so TSan cannot see its synchronisation and would
# report Open MPI's own accesses to the buffers handed to it; the threaded kernel itself is
# covered by the in-process tests under TSan.
if(UAVWARP_SANITIZE STREQUAL "thread")
  message(STATUS "tests/mpi: skipped under ThreadSanitizer (Open MPI is not instrumented)")
  return()
endif()

set(SAME ${CMAKE_CURRENT_SOURCE_DIR}/same_results.sh)
set(PHOLD ${PROJECT_SOURCE_DIR}/configs/phold.toml)
set(SMALL ${PROJECT_SOURCE_DIR}/configs/small.toml)
set(PHOLD_SHORT --set run.end_time=40 --set phold.actors=1024)
# Open MPI's allocations live to the end of the process (LeakSanitizer would report them).
set(MPI_ENV "ASAN_OPTIONS=detect_leaks=0")

# Under ASan (about ten times slower) a subset: one of each kind.
set(ASAN_SUBSET phold.R2T2K16 phold.R3T1K12 phold.lookahead0 small.team phold.progress_thread
                phold.rank_moves small.rank_moves)
function(mpi_test name ranks threads)
  if(UAVWARP_SANITIZE STREQUAL "address" AND NOT name IN_LIST ASAN_SUBSET)
    return()
  endif()
  add_test(NAME mpi.${name} COMMAND ${SAME} $<TARGET_FILE:uavwarp> ${ARGN})
  math(EXPR cpus "${ranks} * ${threads}")
  set_tests_properties(mpi.${name} PROPERTIES TIMEOUT 600 PROCESSORS ${cpus}
                       ENVIRONMENT "${MPI_ENV}" LABELS mpi)
endfunction()

# PHOLD: every R x T of the issue, several K (K = 4 R T and 8 R T).
foreach(r 1 2 3)
  foreach(t 1 2)
    math(EXPR k4 "4 * ${r} * ${t}")
    math(EXPR k8 "8 * ${r} * ${t}")
    mpi_test(phold.R${r}T${t}K${k4} ${r} ${t} ${PHOLD} ${r} ${t} ${k4} ${PHOLD_SHORT})
    mpi_test(phold.R${r}T${t}K${k8} ${r} ${t} ${PHOLD} ${r} ${t} ${k8} ${PHOLD_SHORT} --seed 7)
  endforeach()
endforeach()
mpi_test(phold.lookahead0 2 2 ${PHOLD} 2 2 16 ${PHOLD_SHORT} --set phold.lookahead=0)
mpi_test(phold.remote1 3 1 ${PHOLD} 3 1 12 ${PHOLD_SHORT} --set phold.remote=1.0)
mpi_test(phold.trace 2 1 ${PHOLD} 2 1 8 ${PHOLD_SHORT} --set phold.trace=true)
mpi_test(phold.cereal_state 2 2 ${PHOLD} 2 2 16 ${PHOLD_SHORT} --set phold.state_bytes=64)
# A progress thread per process moves the events (kernel.mpi_progress), in one run and in one
# checkpointed in segments (what it holds between them is still in transit).
mpi_test(phold.progress_thread 2 2 ${PHOLD} 2 2 16 ${PHOLD_SHORT}
         --set "kernel.mpi_progress=\"thread\"")
mpi_test(phold.progress_thread.segments 3 1 ${PHOLD} 3 1 12 ${PHOLD_SHORT}
         --set "kernel.mpi_progress=\"thread\"" --checkpoint-every 7 --seed 5)

# LPs moving between processes at segment ends (kernel.rank_balance_every; forced, so that they
# move whatever the speeds): back and forth across each bound, with rollbacks across processes,
# with several workers per process, with checkpoints between the moves, and on the UAV model.
set(MOVES --set kernel.tuning.rank_forced_moves=3)
mpi_test(phold.rank_moves 3 1 ${PHOLD} 3 1 12 ${PHOLD_SHORT} ${MOVES}
         --set kernel.rank_balance_every=3)
mpi_test(phold.rank_moves.T2 2 2 ${PHOLD} 2 2 16 ${PHOLD_SHORT} ${MOVES}
         --set kernel.rank_balance_every=2.5 --set phold.remote=1.0 --seed 9)
mpi_test(phold.rank_moves.checkpoints 2 1 ${PHOLD} 2 1 12 ${PHOLD_SHORT} ${MOVES}
         --set kernel.rank_balance_every=3 --checkpoint-every 7 --set phold.state_bytes=64)
mpi_test(small.rank_moves 2 1 ${SMALL} 2 1 12 --set "uav.strategy=\"team\"" ${MOVES}
         --set kernel.rank_balance_every=400 --set kernel.window=0 --seed 4)
foreach(t phold.rank_moves phold.rank_moves.T2 phold.rank_moves.checkpoints small.rank_moves)
  if(TEST mpi.${t})
    set_tests_properties(mpi.${t} PROPERTIES ENVIRONMENT
                         "${MPI_ENV};UAVWARP_EXPECT_RANK_MOVES=1")
  endif()
endforeach()

# The UAV model, each strategy: unbounded optimism (rollbacks across processes) and the
# model's own window (every event below the safe horizon).
foreach(s self-interested sharing team)
  mpi_test(small.${s} 2 2 ${SMALL} 2 2 8 --set "uav.strategy=\"${s}\"" --set kernel.window=0)
  mpi_test(small.${s}.R3 3 1 ${SMALL} 3 1 12 --set "uav.strategy=\"${s}\"" --set kernel.window=0
           --seed 3)
endforeach()
mpi_test(small.team.progress_thread 2 2 ${SMALL} 2 2 8 --set "uav.strategy=\"team\""
         --set kernel.window=0 --set "kernel.mpi_progress=\"thread\"" --seed 2)
if(NOT UAVWARP_SANITIZE STREQUAL "address")
  mpi_test(small.window 3 1 ${SMALL} 3 1 12)
  set_tests_properties(mpi.small.window PROPERTIES ENVIRONMENT
                       "${MPI_ENV};UAVWARP_EXPECT_ROLLBACKS=0")
endif()

# Checkpoints taken across processes and resumed by as many, by another count or by one process,
# and runs killed at random moments (fewer under ASan).
add_test(NAME mpi.checkpoints COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checkpoints.sh
         $<TARGET_FILE:uavwarp> ${PHOLD} ${SMALL})
if(UAVWARP_SANITIZE STREQUAL "address")
  set(CHECKPOINTS_ENV "UAVWARP_KILL_CYCLES=1;UAVWARP_CHECKPOINTS_QUICK=1")
else()
  set(CHECKPOINTS_ENV "UAVWARP_KILL_CYCLES=3")
endif()
set_tests_properties(mpi.checkpoints PROPERTIES TIMEOUT 600 PROCESSORS 2 LABELS mpi
                     ENVIRONMENT "${MPI_ENV};${CHECKPOINTS_ENV}")

add_test(NAME mpi.faults COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/faults.sh $<TARGET_FILE:uavwarp> ${PHOLD})
set_tests_properties(mpi.faults PROPERTIES TIMEOUT 300 PROCESSORS 2 ENVIRONMENT "${MPI_ENV}"
                     LABELS mpi)

# Two ranks in two network namespaces joined by a veth pair, over TCP (skipped without root).
add_test(NAME mpi.veth COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/veth.sh $<TARGET_FILE:uavwarp> ${PHOLD}
         ${PHOLD_SHORT})
set_tests_properties(mpi.veth PROPERTIES TIMEOUT 300 PROCESSORS 2 ENVIRONMENT "${MPI_ENV}"
                     SKIP_RETURN_CODE 77 LABELS mpi RUN_SERIAL TRUE)
