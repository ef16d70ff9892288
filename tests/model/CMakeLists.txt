# Tests of headwarp::model.
headwarp_add_test(model_test
  SOURCES template_model_test.cpp logistic_test.cpp corpus_test.cpp evaluate_test.cpp
          adapt_test.cpp
  DEPS headwarp::model headwarp::motion
  LABELS unit)
headwarp_add_test(model_data_test
  SOURCES model_data_test.cpp
  DEPS headwarp::model headwarp::motion
  LABELS data e2e)
