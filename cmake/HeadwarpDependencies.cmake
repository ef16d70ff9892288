# Every third-party library, found once. All come from Debian 12 packages that
# scripts/install-deps.sh installs. Each is linked PRIVATE to the one module that uses it.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenSSL REQUIRED)  # SHA-256 content hashes for provenance
find_package(TBB REQUIRED)

# FFmpeg 5.1: only media/ includes these headers.
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswresample
                  libswscale)
# npz archives (motion import).
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(ZLIB REQUIRED)  # CRC-32 of stored npz members
# Rendering: Embree 3 has no pkg-config file; its CMake config gives the target `embree`.
find_package(embree 3 REQUIRED)
# OpenImageIO's CMake config is broken as shipped in Debian 12; pkg-config works.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# tinygltf ships as a shared library with its implementation compiled in.
find_library(TINYGLTF_LIBRARY tinygltf REQUIRED)
find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
add_library(headwarp_tinygltf INTERFACE)
target_link_libraries(headwarp_tinygltf INTERFACE ${TINYGLTF_LIBRARY})
target_include_directories(headwarp_tinygltf SYSTEM INTERFACE ${TINYGLTF_INCLUDE_DIR})

if(HEADWARP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(HEADWARP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# No -ffast-math anywhere: images are compared bit for bit and curves byte for byte.
if(HEADWARP_FUZZ)
  # libFuzzer targets (tests/fuzz): every library instrumented for coverage and the
  # sanitizers; only the targets link libFuzzer's main (-fsanitize=fuzzer).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(HEADWARP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
