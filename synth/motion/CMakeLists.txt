# headwarp::motion: motion import/export (CSV, marker CSV, BVH, SMPL-X npz), resampling,
# template shapes and segmentation, motion states. libzip (npz) and zlib (CRC-32)
# are private to this module.
headwarp_add_library(motion
  SOURCES motion_io.cpp read_options.cpp npy.cpp bvh.cpp markers.cpp motive_csv.cpp templates.cpp states.cpp
          analysis.cpp motion_level.cpp
  PUBLIC_DEPS headwarp::core
  PRIVATE_DEPS PkgConfig::LIBZIP ZLIB::ZLIB)
