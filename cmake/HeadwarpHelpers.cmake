# Helpers that every module and test uses, so flags and layout stay the same everywhere.

# Warnings for our own code only (never for third-party headers, which are SYSTEM).
function(headwarp_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
                                           -Wnon-virtual-dtor -Wimplicit-fallthrough)
  if(HEADWARP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# headwarp_add_library(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Makes the static library headwarp_<name> with the alias headwarp::<name>. Headers are
# included from the repository root: #include "synth/features/framing.h".
function(headwarp_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(headwarp_${name} STATIC ${ARG_SOURCES})
  add_library(headwarp::${name} ALIAS headwarp_${name})
  target_include_directories(headwarp_${name} PUBLIC "${PROJECT_SOURCE_DIR}")
  target_link_libraries(headwarp_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  headwarp_set_warnings(headwarp_${name})
endfunction()

# headwarp_add_test(<name> SOURCES ... DEPS ... LABELS unit|golden|e2e|data ... [TIMEOUT s])
# One GoogleTest executable, registered with CTest test by test. Tests labelled `data` read
# ../shared/data (HEADWARP_DATA_DIR) and skip with a message when it is absent.
function(headwarp_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} headwarp::test_support GTest::gtest_main
                                        GTest::gmock)
  headwarp_set_warnings(${name})
  if(HEADWARP_TEST_OPTIMIZATION)
    target_compile_options(${name} PRIVATE ${HEADWARP_TEST_OPTIMIZATION})
  endif()
  # `headwarp_unit_tests` builds every unit-labelled test (the asan preset runs only those).
  if("unit" IN_LIST ARG_LABELS)
    if(NOT TARGET headwarp_unit_tests)
      add_custom_target(headwarp_unit_tests)
    endif()
    add_dependencies(headwarp_unit_tests ${name})
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  # The data, source and build directories are compiled into headwarp::test_support
  # (tests/CMakeLists.txt); the environment variables of the same names override them.
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
    DISCOVERY_TIMEOUT 60)
endfunction()
