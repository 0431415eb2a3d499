# Fuzzing (docs/testing.md, Fuzzing). The targets live in tests/fuzz, one
# LLVMFuzzerTestOneInput each, with a seed corpus in tests/fuzz/corpus/TARGET.
#
# EMBERT_FUZZ (clang only) builds them as libFuzzer binaries with ASan and
# UBSan; every library they link is compiled with
# -fsanitize=fuzzer-no-link,address,undefined (coverage and sanitizers without
# libFuzzer's main). scripts/fuzz configures such a build in build-fuzz.
# Without it (gcc, CI's main build) the same sources link
# tests/fuzz/replay_main.cc, and ctest replays each corpus plus deterministic
# mutations of it.
option(EMBERT_FUZZ "Build the fuzz targets with libFuzzer, ASan and UBSan (clang only)" OFF)
# In a main build: also run each target under libFuzzer for a few seconds in
# ctest, building the fuzz build first (scripts/fuzz). Also on when the fuzz
# build below exists at configure time.
option(EMBERT_FUZZ_CHECK "ctest runs each fuzz target under libFuzzer (builds build-fuzz)" OFF)
set(EMBERT_FUZZ_DIR ${PROJECT_SOURCE_DIR}/build-fuzz CACHE PATH "The libFuzzer build of scripts/fuzz")
set(EMBERT_FUZZ_CHECK_SECONDS 10 CACHE STRING "Seconds of libFuzzer per target in ctest")

if(EMBERT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "EMBERT_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++")
  endif()
  # after the project's own flags, so that -O and the sanitizers apply to every library
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -gline-tables-only)
  add_link_options(-fsanitize=address,undefined)
endif()
