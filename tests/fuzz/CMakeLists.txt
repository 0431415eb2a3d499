# The fuzz targets (cmake/Fuzz.cmake): one LLVMFuzzerTestOneInput each, its
# seed corpus in corpus/<name>, the inputs of its fixed findings in regressions/<name>. Under EMBERT_FUZZ they are libFuzzer binaries;
# otherwise they link replay_main.cc and ctest replays each corpus plus
# deterministic mutations (fuzz.<name>.replay), and the service and state-log
# targets also check that their seeds are taken as meant (fuzz.<name>.seeds).
set(EMBERT_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

add_library(embert_fuzz_support STATIC fuzz_support.cc service_call.cc)
target_include_directories(embert_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embert_fuzz_support PUBLIC embert_rpc gRPC::grpc++ protobuf::libprotobuf
                      PRIVATE spdlog::spdlog absl::strings absl::synchronization)
target_compile_definitions(embert_fuzz_support PRIVATE EMBERT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           EMBERT_BINARY_DIR="${CMAKE_BINARY_DIR}")
embert_target_defaults(embert_fuzz_support)

add_custom_target(embert_fuzz_targets)
set(EMBERT_FUZZ_TARGET_NAMES "" CACHE INTERNAL "")

# embert_add_fuzz_target(<name> SOURCES <files> LIBS <targets> MUTATIONS <n> [SEEDS_ACCEPTED])
# Builds fuzz_<name>; SEEDS_ACCEPTED adds the fuzz.<name>.seeds test.
function(embert_add_fuzz_target name)
  cmake_parse_arguments(ARG "SEEDS_ACCEPTED" "MUTATIONS" "SOURCES;LIBS" ${ARGN})
  set(target fuzz_${name})
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE embert_fuzz_support ${ARG_LIBS})
  embert_target_defaults(${target})
  add_dependencies(embert_fuzz_targets ${target})
  set(EMBERT_FUZZ_TARGET_NAMES ${EMBERT_FUZZ_TARGET_NAMES} ${name} CACHE INTERNAL "")
  if(EMBERT_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    return()
  endif()
  target_sources(${target} PRIVATE replay_main.cc)
  # regressions/<name>: the inputs of the target's findings, fixed since (not seeds: they are refused)
  set(inputs ${EMBERT_FUZZ_CORPUS}/${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  add_test(NAME fuzz.${name}.replay COMMAND ${target} --mutations ${ARG_MUTATIONS} ${inputs})
  set_tests_properties(fuzz.${name}.replay PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
  if(ARG_SEEDS_ACCEPTED)
    add_test(NAME fuzz.${name}.seeds COMMAND ${target} --mutations 0 ${EMBERT_FUZZ_CORPUS}/${name})
    set_tests_properties(fuzz.${name}.seeds PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;EMBERT_FUZZ_EXPECT_ACCEPTED=1")
  endif()
endfunction()

embert_add_fuzz_target(agent_requests SOURCES agent_requests_fuzz.cc agent_daemon.cc LIBS embert_server
                       MUTATIONS 300 SEEDS_ACCEPTED)
embert_add_fuzz_target(session_log SOURCES session_log_fuzz.cc agent_daemon.cc LIBS embert_server MUTATIONS 300
                       SEEDS_ACCEPTED)
embert_add_fuzz_target(daemon_config SOURCES daemon_config_fuzz.cc LIBS embert_server MUTATIONS 3000)
embert_add_fuzz_target(record_log SOURCES record_log_fuzz.cc LIBS embert_rpc MUTATIONS 5000)
embert_add_fuzz_target(model_config SOURCES model_config_fuzz.cc model_probe.cc LIBS embert_model MUTATIONS 2000)
embert_add_fuzz_target(safetensors SOURCES safetensors_fuzz.cc LIBS embert_model MUTATIONS 5000)
embert_add_fuzz_target(traj_data SOURCES traj_data_fuzz.cc LIBS embert_sim MUTATIONS 1000)
embert_add_fuzz_target(traj_json SOURCES traj_json_fuzz.cc LIBS embert_sim MUTATIONS 1000)
embert_add_fuzz_target(mask_rle SOURCES mask_rle_fuzz.cc LIBS embert_sim MUTATIONS 5000)
embert_add_fuzz_target(npy SOURCES npy_fuzz.cc LIBS embert_sim MUTATIONS 5000)
if(EMBERT_WITH_RENDERING)
  # the simulator renders: headless EGL (llvmpipe) and the class meshes of the build
  embert_add_fuzz_target(sim_requests SOURCES sim_requests_fuzz.cc sim_daemon.cc LIBS embert_sim_service
                         MUTATIONS 30 SEEDS_ACCEPTED)
  embert_add_fuzz_target(episode_log SOURCES episode_log_fuzz.cc LIBS embert_sim_service
                         MUTATIONS 30 SEEDS_ACCEPTED)
  add_dependencies(fuzz_sim_requests embert_render_assets)
  add_dependencies(fuzz_episode_log embert_render_assets)

  # writes the seed corpus from real calls on both daemons (make_corpus.cc); the
  # test writes it into the build tree, which keeps the maker working
  if(NOT EMBERT_FUZZ)
    add_executable(embert_fuzz_make_corpus make_corpus.cc agent_daemon.cc sim_daemon.cc)
    target_link_libraries(embert_fuzz_make_corpus PRIVATE embert_fuzz_support embert_server embert_client
                          embert_sim_service)
    embert_target_defaults(embert_fuzz_make_corpus)
    add_dependencies(embert_fuzz_make_corpus embert_render_assets)
    add_test(NAME fuzz.make_corpus COMMAND embert_fuzz_make_corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus)
  endif()
endif()

# short libFuzzer runs from a main build: scripts/fuzz builds build-fuzz once (fixture), then runs each
if(NOT EMBERT_FUZZ AND (EMBERT_FUZZ_CHECK OR EXISTS ${EMBERT_FUZZ_DIR}/build.ninja))
  add_test(NAME fuzz.libfuzzer_build COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz --build-only)
  set_tests_properties(fuzz.libfuzzer_build PROPERTIES FIXTURES_SETUP embert_libfuzzer
                       ENVIRONMENT "EMBERT_FUZZ_DIR=${EMBERT_FUZZ_DIR}" TIMEOUT 3600)
  foreach(name ${EMBERT_FUZZ_TARGET_NAMES})
    add_test(NAME fuzz.${name}.libfuzzer
             COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz ${name} --time ${EMBERT_FUZZ_CHECK_SECONDS} --no-build
                     -- -seed=1)
    set_tests_properties(fuzz.${name}.libfuzzer PROPERTIES FIXTURES_REQUIRED embert_libfuzzer
                         ENVIRONMENT "EMBERT_FUZZ_DIR=${EMBERT_FUZZ_DIR}")
  endforeach()
endif()
