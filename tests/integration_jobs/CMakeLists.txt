# The jobs end to end through the calfree program with the real plugins: pretraining's
# reproducibility for any thread count, interruption and --resume, evaluation and tracking.
add_executable(jobs_test jobs_test.cpp)
target_include_directories(jobs_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(jobs_test PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(jobs_test PRIVATE
  CALFREE_BIN="$<TARGET_FILE:calfree>"
  TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  CALFREE_CONFIGS="${PROJECT_SOURCE_DIR}/configs"
  CALFREE_TESTS="${PROJECT_SOURCE_DIR}/tests")
add_dependencies(jobs_test calfree)
calfree_warnings(jobs_test)
math(EXPR jobs_timeout "300 * ${CALFREE_TEST_TIME_SCALE}")
gtest_discover_tests(jobs_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${jobs_timeout})

# SIGKILL at random moments: the file stays sound and holds every batch reported committed, and
# --resume reaches the uninterrupted run's database (the SQLite C API checks the file); one
# writer at a time, readers during a run, a killed writer releases the file
add_executable(crash_safety_test crash_safety_test.cpp)
target_include_directories(crash_safety_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(crash_safety_test PRIVATE GTest::gtest_main SQLite::SQLite3
                      nlohmann_json::nlohmann_json)
target_compile_definitions(crash_safety_test PRIVATE
  CALFREE_TEST_TIME_SCALE=${CALFREE_TEST_TIME_SCALE}
  CALFREE_BIN="$<TARGET_FILE:calfree>"
  CALFREE_CONFIGS="${PROJECT_SOURCE_DIR}/configs")
add_dependencies(crash_safety_test calfree calfree_plugin_bullet_pa10 calfree_plugin_projected
                 calfree_plugin_neighbour_spsa calfree_plugin_database_only)
calfree_warnings(crash_safety_test)
# 25 pretraining runs: about 25 s normally, 150 s alone under ASan's fake stacks, twice that
# beside another test (CALFREE_TEST_TIME_SCALE: tests/CMakeLists.txt)
math(EXPR crash_safety_timeout "300 * ${CALFREE_TEST_TIME_SCALE}")
gtest_discover_tests(crash_safety_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${crash_safety_timeout})

# two ranks sending each other a large message through Ranks before either receives (run by
# mpi_test under mpirun)
add_executable(ranks_exchange ranks_exchange.cpp)
target_link_libraries(ranks_exchange PRIVATE calfree::engine)
calfree_warnings(ranks_exchange)

# pretrain --mpi under a real mpirun, 2 ranks: the same database as one process for 1 and 2
# threads per rank, rank 0 alone prints, a failing rank's message, a killed rank, SIGTERM,
# --resume with another rank count, sends that do not wait for their receiver (skipped when the
# build has no MPI)
add_executable(mpi_test mpi_test.cpp)
target_include_directories(mpi_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(mpi_test PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(mpi_test PRIVATE
  CALFREE_BIN="$<TARGET_FILE:calfree>"
  TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  CALFREE_CONFIGS="${PROJECT_SOURCE_DIR}/configs"
  MPIEXEC="${MPIEXEC_EXECUTABLE}"
  RANKS_EXCHANGE="$<TARGET_FILE:ranks_exchange>"
  $<$<BOOL:${CALFREE_HAVE_MPI}>:CALFREE_HAVE_MPI=1>)
add_dependencies(mpi_test calfree ranks_exchange calfree_plugin_bullet_pa10 calfree_plugin_projected
                 calfree_plugin_neighbour_spsa calfree_plugin_database_only)
calfree_warnings(mpi_test)
gtest_discover_tests(mpi_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${jobs_timeout})
