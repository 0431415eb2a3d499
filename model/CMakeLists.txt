# embert_safetensors: the safetensors reader and writer alone (no Eigen), for
# the model's weights and for embert-sim's training shards (one writer for both).
add_library(embert_safetensors STATIC src/safetensors.cc)
target_include_directories(embert_safetensors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_safetensors PUBLIC absl::status absl::statusor absl::strings
                      PRIVATE nlohmann_json::nlohmann_json)
embert_target_defaults(embert_safetensors)

# embert_model: the EmBERT network in Eigen (DESIGN §3). No gRPC here.
add_library(embert_model STATIC
  src/attention.cc
  src/config.cc
  src/decoder.cc
  src/encoder.cc
  src/gemm.cc
  src/gemm_eigen_avx2.cc
  src/gemm_eigen_avx512.cc
  src/gemm_eigen_generic.cc
  src/gemm_kernel.cc
  src/model.cc
  src/ops.cc
  src/packed.cc
  src/qgemm.cc
  src/qgemm_avx2.cc
  src/qgemm_avx512.cc
  src/qgemm_generic.cc
  src/session.cc
  src/sgemm.cc
  src/sgemm_avx2.cc
  src/sgemm_avx512.cc
  src/sgemm_generic.cc
  src/tokenizer.cc
  src/weights.cc
)
target_include_directories(embert_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_model
  PUBLIC embert_safetensors absl::status absl::statusor absl::strings
  PRIVATE absl::synchronization nlohmann_json::nlohmann_json Eigen3::Eigen OpenMP::OpenMP_CXX)
embert_target_defaults(embert_model)
# gcc 12 warns falsely inside its own AVX-512 intrinsics (_mm512_undefined_ps) as Eigen uses them
set_source_files_properties(src/gemm.cc src/gemm_eigen_generic.cc src/packed.cc src/sgemm_avx512.cc PROPERTIES
                            COMPILE_OPTIONS "-Wno-maybe-uninitialized;-Wno-uninitialized")
# Eigen's products per instruction set (src/gemm_eigen.h): Eigen chooses its kernels from
# these flags; its namespace is renamed in each, and gemm.cc runs one only where cpuid allows
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(src/gemm_eigen_avx2.cc PROPERTIES
                              COMPILE_OPTIONS "-mavx2;-mfma;-Wno-maybe-uninitialized;-Wno-uninitialized")
  set_source_files_properties(src/gemm_eigen_avx512.cc PROPERTIES
                              COMPILE_OPTIONS "-mavx512f;-mfma;-Wno-maybe-uninitialized;-Wno-uninitialized")
endif()
# unfused multiply-adds in the generic kernel, the same in every tile shape (sgemm.h)
set_source_files_properties(src/sgemm_generic.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
# the int8 kernels' dequantisation rounds each multiply and add on its own, in all three (qgemm.h)
set_source_files_properties(src/qgemm_generic.cc src/qgemm_avx2.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
set_source_files_properties(src/qgemm_avx512.cc PROPERTIES
                            COMPILE_OPTIONS "-ffp-contract=off;-Wno-maybe-uninitialized;-Wno-uninitialized")

if(EMBERT_BUILD_BENCHMARKS)
  add_executable(embert_model_bench bench/bench_model.cc)
  # the kernel figures call the private Linear / sgemm (src/gemm.h, src/sgemm.h)
  target_include_directories(embert_model_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(embert_model_bench PRIVATE embert_model nlohmann_json::nlohmann_json Eigen3::Eigen
                        OpenMP::OpenMP_CXX)
  embert_target_defaults(embert_model_bench)
  set_source_files_properties(bench/bench_model.cc PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized;-Wno-uninitialized")
  # int8 against fp32 over recorded episodes (datagen shards), in process
  add_executable(embert_model_agreement bench/agreement.cc)
  target_link_libraries(embert_model_agreement PRIVATE embert_model nlohmann_json::nlohmann_json)
  embert_target_defaults(embert_model_agreement)
endif()
