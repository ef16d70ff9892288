headwarp_add_test(core_test
  SOURCES rotation_test.cpp curve_test.cpp status_test.cpp csv_test.cpp file_util_test.cpp
          image_test.cpp parallel_test.cpp random_test.cpp system_test.cpp
  DEPS headwarp::core
  LABELS unit)
