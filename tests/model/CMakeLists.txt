embert_add_gtest(embert_model_tests
  SOURCES config_test.cc
  LIBS embert_model)

# Parity with the PyTorch reference. The reference model folder, episode and
# outputs are generated at test time into the build dir (ctest fixtures).
add_executable(embert_model_parity_tests parity_test.cc)
target_link_libraries(embert_model_parity_tests PRIVATE embert_model nlohmann_json::nlohmann_json
                      GTest::gtest GTest::gtest_main)
embert_target_defaults(embert_model_parity_tests)

set(parity_env "PYTHONPATH=${PROJECT_SOURCE_DIR}/train;OMP_NUM_THREADS=1")
foreach(size small full)
  set(dir ${CMAKE_BINARY_DIR}/model_parity/${size})
  if(size STREQUAL "small")
    set(args --size small --steps 40 --min-advances 2)
    set(tol 1e-4)
  else()
    set(args --size full --steps 3 --min-advances 0)
    set(tol 1e-3)
  endif()
  add_test(NAME model.parity_${size}.reference
           COMMAND ${EMBERT_PYTHON} -m embert.parity ${dir} ${args}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(model.parity_${size}.reference PROPERTIES
    ENVIRONMENT "${parity_env}" FIXTURES_SETUP model_parity_${size})
  add_test(NAME model.parity_${size} COMMAND embert_model_parity_tests
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(model.parity_${size} PROPERTIES
    ENVIRONMENT "EMBERT_PARITY_DIR=${dir};EMBERT_PARITY_TOL=${tol};OMP_NUM_THREADS=1"
    FIXTURES_REQUIRED model_parity_${size})
endforeach()
