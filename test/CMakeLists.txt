# Test code compiles at -O1 in the optimised builds. The libraries under test keep the build type's
# flags (-O3 in Release: what ships, and what the tests exercise); only the test translation units
# (gtest's macros, reference solutions, fixtures, and the header-only and inline code they
# instantiate, e.g. Eigen's, whose copy the linker may take from them) drop to -O1, which about
# halves their compile time (test_contact_scenario.cpp: 38.7 s at -O3, 22.7 s at -O1; test code
# was half of CI's build). GCC and clang take the last -O, which comes after the build type's.
option(DOCKHIL_TESTS_FAST_BUILD "Compile test code at -O1 in Release and RelWithDebInfo builds" ON)
if(DOCKHIL_TESTS_FAST_BUILD)
  add_compile_options("$<$<CONFIG:Release,RelWithDebInfo>:-O1>")
endif()

# dockhil_add_test(NAME name SOURCES ... LIBS ... LABELS ...)
function(dockhil_add_test)
  cmake_parse_arguments(T "ALLOC_COUNTER" "NAME" "SOURCES;LIBS;LABELS" ${ARGN})
  if(T_ALLOC_COUNTER)
    # The allocation counter (support/alloc_counter.h) replaces the global operator new.
    list(APPEND T_SOURCES ${PROJECT_SOURCE_DIR}/test/support/alloc_counter.cpp)
  endif()
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main dockhil_options)
  target_compile_definitions(${T_NAME} PRIVATE DOCKHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(${T_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/test)
  add_test(NAME ${T_NAME} COMMAND ${T_NAME} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT 600)
endfunction()

add_subdirectory(unit)
add_subdirectory(integration)
add_subdirectory(vcan)
