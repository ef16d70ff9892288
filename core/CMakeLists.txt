# headwarp::core: value types every module shares. Only Eigen (public: it is in the types),
# OpenSSL's libcrypto (private: SHA-256) and TBB (private: ParallelFor) are used here.
execute_process(COMMAND git describe --always --dirty --abbrev=12
                WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}" OUTPUT_VARIABLE HEADWARP_GIT_REVISION
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT HEADWARP_GIT_REVISION)
  set(HEADWARP_GIT_REVISION "unknown")
endif()
# Only this generated source holds the revision (core/version.h declares it), so a commit
# recompiles one file, not every file that reports the version.
configure_file(version.cpp.in "${PROJECT_BINARY_DIR}/generated/core/version.cpp" @ONLY)

headwarp_add_library(core
  SOURCES clock.cpp csv.cpp curve.cpp file_util.cpp image.cpp interrupt.cpp log.cpp parallel.cpp
          progress.cpp resources.cpp rotation.cpp status.cpp system.cpp
          "${PROJECT_BINARY_DIR}/generated/core/version.cpp"
  PUBLIC_DEPS Eigen3::Eigen Threads::Threads
  PRIVATE_DEPS OpenSSL::Crypto TBB::tbb)
# The source tree, the last place ResourceRoot() looks for models/ and scenes/ (core/resources.h).
set_source_files_properties(resources.cpp PROPERTIES
  COMPILE_DEFINITIONS "HEADWARP_SOURCE_ROOT=\"${PROJECT_SOURCE_DIR}\"")
