# Unit tests that need no model folder.
embert_add_gtest(embert_model_tests
  SOURCES config_test.cc safetensors_test.cc tokenizer_test.cc
  LIBS embert_model nlohmann_json::nlohmann_json)

# the packed-weight products (model/src/sgemm.h, int8: qgemm.h), private headers of
# embert_model, and their run-time kernel choice; the row kernels (ops.h)
embert_add_gtest(embert_sgemm_tests SOURCES sgemm_test.cc gemm_kernel_test.cc qgemm_test.cc ops_test.cc LIBS embert_model)
target_include_directories(embert_sgemm_tests PRIVATE ${PROJECT_SOURCE_DIR}/model/src)

# Tests on a model folder: parity with the PyTorch reference, loader refusals,
# sessions and the allocation check. The reference model folder, episode and
# outputs are generated at test time into the build dir (ctest fixtures).
add_executable(embert_model_folder_tests parity_test.cc model_folder_test.cc gemm_kernel_model_test.cc
               int8_model_test.cc)
target_link_libraries(embert_model_folder_tests PRIVATE embert_model nlohmann_json::nlohmann_json
                      GTest::gtest GTest::gmock GTest::gtest_main)
embert_target_defaults(embert_model_folder_tests)

# replaces the allocation functions, so it is its own binary
add_executable(embert_model_alloc_test alloc_test.cc)
target_link_libraries(embert_model_alloc_test PRIVATE embert_model nlohmann_json::nlohmann_json
                      GTest::gtest GTest::gtest_main ${CMAKE_DL_LIBS})
embert_target_defaults(embert_model_alloc_test)

# small_agent: the small model with object_heading "agent" (headings relative to the agent's facing);
# small_masked: with decoder_mask_empty_memory (the decoder skips the empty memory slots);
# small_target: with actor_reads_target (the actor also reads the object scorer's choice);
# small_tags: and object_tags (each detection's embedding also reads a class distribution)
foreach(size small small_agent small_masked small_target small_tags full)
  set(dir ${CMAKE_BINARY_DIR}/model_parity/${size})
  if(size STREQUAL "small")
    set(args --size small --steps 40 --min-advances 2)
    set(tol 1e-4)
  elseif(size STREQUAL "small_agent")
    set(args --size small --steps 40 --min-advances 2 --object-heading agent)
    set(tol 1e-4)
  elseif(size STREQUAL "small_masked")
    set(args --size small --steps 40 --min-advances 2 --object-heading agent --mask-empty-memory)
    set(tol 1e-4)
  elseif(size STREQUAL "small_target")
    set(args --size small --steps 40 --min-advances 2 --object-heading agent --actor-reads-target)
    set(tol 1e-4)
  elseif(size STREQUAL "small_tags")
    set(args --size small --steps 40 --min-advances 2 --object-heading agent --actor-reads-target
             --object-tags 12)
    set(tol 1e-4)
  else()
    set(args --size full --steps 3 --min-advances 0)
    set(tol 1e-3)
  endif()
  add_test(NAME model.parity_${size}.reference
           COMMAND ${EMBERT_PYTHON} -m embert.parity ${dir} ${args}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(model.parity_${size}.reference PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/train;OMP_NUM_THREADS=1"
    FIXTURES_SETUP model_parity_${size})
  add_test(NAME model.parity_${size} COMMAND embert_model_folder_tests --gtest_filter=ParityTest.*
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(model.parity_${size} PROPERTIES
    ENVIRONMENT "EMBERT_PARITY_DIR=${dir};EMBERT_PARITY_TOL=${tol};OMP_NUM_THREADS=1"
    FIXTURES_REQUIRED model_parity_${size})
endforeach()
# the full-size pair writes ~390 MB of random weights and runs 12x768 steps
set_tests_properties(model.parity_full.reference model.parity_full PROPERTIES LABELS slow)

# int8 (model/src/qgemm.h): the reference outputs are PyTorch's simulation of the int8 model
# (train/embert/quantize.py), on the small model with every optional head; C++ quantises the
# fp32 folder at load (parity_small_int8) or loads the folder of int8 weights the converter
# wrote (parity_small_int8_folder), and both must match the simulation: h_t within 1e-5 on
# 80% of the steps, every value within 0.05 (a step where float noise upstream moves one
# activation across a rounding boundary moves h_t by up to 0.04)
set(dir ${CMAKE_BINARY_DIR}/model_parity/small_int8)
add_test(NAME model.parity_small_int8.reference
         COMMAND ${EMBERT_PYTHON} -m embert.parity ${dir} --size small --steps 40 --min-advances 2
                 --object-heading agent --actor-reads-target --object-tags 12 --int8
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(model.parity_small_int8.reference PROPERTIES
  ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/train;OMP_NUM_THREADS=1"
  FIXTURES_SETUP model_parity_small_int8)
foreach(folder model model-int8)
  set(name model.parity_small_int8)
  if(folder STREQUAL "model-int8")
    set(name model.parity_small_int8_folder)
  endif()
  add_test(NAME ${name} COMMAND embert_model_folder_tests --gtest_filter=ParityTest.*
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "EMBERT_PARITY_DIR=${dir};EMBERT_PARITY_MODEL=${folder};EMBERT_PARITY_WEIGHTS=int8;EMBERT_PARITY_TOL=0.05;EMBERT_PARITY_MIN_EXACT=0.8;OMP_NUM_THREADS=1"
    FIXTURES_REQUIRED model_parity_small_int8)
endforeach()

# int8 against fp32 on the same weights (tests/model/int8_model_test.cc): the shipped small
# model, the small int8 parity folder and the full-size random model of parity_full
add_test(NAME model.int8 COMMAND embert_model_folder_tests --gtest_filter=Int8*:-*FullSize*
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(model.int8 PROPERTIES
  ENVIRONMENT "EMBERT_SMALL_MODEL_DIR=${PROJECT_SOURCE_DIR}/models/embert-small;EMBERT_PARITY_DIR=${dir};OMP_NUM_THREADS=2"
  FIXTURES_REQUIRED model_parity_small_int8)
add_test(NAME model.int8_full COMMAND embert_model_folder_tests --gtest_filter=Int8*FullSize*
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(model.int8_full PROPERTIES
  ENVIRONMENT "EMBERT_FULL_MODEL_DIR=${CMAKE_BINARY_DIR}/model_parity/full/model;OMP_NUM_THREADS=2"
  FIXTURES_REQUIRED model_parity_full LABELS slow)

foreach(t folder alloc)
  if(t STREQUAL "folder")
    add_test(NAME model.folder COMMAND embert_model_folder_tests --gtest_filter=-ParityTest.*:Int8*
             WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  else()
    add_test(NAME model.alloc COMMAND embert_model_alloc_test WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  endif()
  set_tests_properties(model.${t} PROPERTIES
    ENVIRONMENT "EMBERT_PARITY_DIR=${CMAKE_BINARY_DIR}/model_parity/small;EMBERT_PARITY_INT8_DIR=${CMAKE_BINARY_DIR}/model_parity/small_int8;OMP_NUM_THREADS=2"
    FIXTURES_REQUIRED "model_parity_small;model_parity_small_int8")
endforeach()

# The portable build on emulated older CPUs (qemu-user): Haswell (AVX2 + FMA, no AVX-512)
# and Nehalem (no AVX). Each runs only the kernels cpuid allows, skips the others with a
# message, and would die of SIGILL if an AVX instruction leaked outside its kernel.
if(NOT EMBERT_NATIVE AND NOT EMBERT_SANITIZE AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  find_program(EMBERT_QEMU_X86_64 qemu-x86_64)
  if(EMBERT_QEMU_X86_64)
    foreach(cpu Haswell Nehalem)
      add_test(NAME model.sgemm_on_${cpu} COMMAND ${EMBERT_QEMU_X86_64} -cpu ${cpu} $<TARGET_FILE:embert_sgemm_tests>)
      add_test(NAME model.folder_on_${cpu}
               COMMAND ${EMBERT_QEMU_X86_64} -cpu ${cpu} $<TARGET_FILE:embert_model_folder_tests>
                       --gtest_filter=-ParityTest.*:Int8*
               WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
      set_tests_properties(model.folder_on_${cpu} PROPERTIES
        ENVIRONMENT "EMBERT_PARITY_DIR=${CMAKE_BINARY_DIR}/model_parity/small;OMP_NUM_THREADS=2"
        FIXTURES_REQUIRED model_parity_small)
    endforeach()
  endif()
endif()
