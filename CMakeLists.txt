cmake_minimum_required(VERSION 3.20)
project(segwave VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Determinism: no fused multiply-add contraction, no fast-math, baseline x86-64 code
# (no -march=native) so that the same source gives the same bits on every machine.
add_compile_options(-Wall -Wextra -ffp-contract=off -fno-fast-math -fno-math-errno)

# The sanitizer build of the tests (scripts/test builds it in build-asan after the normal suite):
# AddressSanitizer and UndefinedBehaviorSanitizer, any report fatal. The flags are recorded in
# the build flags (a checkpoint written by this build says so).
option(SEGWAVE_SANITIZE "Build with -fsanitize=address,undefined (the sanitizer test build)" OFF)
set(SEGWAVE_SANITIZER_FLAGS "")
if(SEGWAVE_SANITIZE)
  set(SEGWAVE_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_compile_options(${SEGWAVE_SANITIZER_FLAGS})
  add_link_options(${SEGWAVE_SANITIZER_FLAGS})
endif()
string(REPLACE ";" " " SEGWAVE_SANITIZER_FLAGS_TEXT "${SEGWAVE_SANITIZER_FLAGS}")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(tomlplusplus 3.3 REQUIRED)
# FindHDF5 probes the C wrapper compiler (h5cc) with a C test program: it needs C enabled.
enable_language(C)
find_package(HDF5 1.10 REQUIRED COMPONENTS C)
find_package(SQLite3 REQUIRED)

# Version header regenerated at every build, so the recorded git commit is never stale.
set(SEGWAVE_GENERATED ${CMAKE_BINARY_DIR}/generated)
add_custom_target(segwave_version ALL
  COMMAND ${CMAKE_COMMAND}
    -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${SEGWAVE_GENERATED}/segwave_version.h
    -DVERSION=${PROJECT_VERSION}
    "-DFLAGS=${CMAKE_BUILD_TYPE} ${CMAKE_CXX_FLAGS} -Wall -Wextra -ffp-contract=off -fno-fast-math -fno-math-errno ${SEGWAVE_SANITIZER_FLAGS_TEXT}"
    -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${SEGWAVE_GENERATED}/segwave_version.h)

add_subdirectory(engine)
add_subdirectory(db)
add_subdirectory(study)

include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
