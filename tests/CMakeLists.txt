# The test suite. Every test, C++ or Python, is registered with CTest.
include(GoogleTest)

# embert_add_gtest(<name> SOURCES <files...> LIBS <targets...>)
# One executable per module keeps link steps few; tests are discovered at ctest time.
function(embert_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    EMBERT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    EMBERT_ALFRED_DIR="${EMBERT_ALFRED_DIR}"
    EMBERT_BINARY_DIR="${CMAKE_BINARY_DIR}")
  embert_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
endfunction()

# embert_add_python_test(<name> <script> [args...]): a Python unittest file run by EMBERT_PYTHON.
function(embert_add_python_test name script)
  add_test(NAME ${name} COMMAND ${EMBERT_PYTHON} ${script} ${ARGN}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT
    "PYTHONPATH=${PROJECT_SOURCE_DIR};EMBERT_BINARY_DIR=${CMAKE_BINARY_DIR};EMBERT_ALFRED_DIR=${EMBERT_ALFRED_DIR};OMP_NUM_THREADS=1")
endfunction()

# the libFuzzer build (scripts/fuzz, cmake/Fuzz.cmake) holds the fuzz targets only
if(EMBERT_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

file(GLOB test_modules LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${test_modules})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
