# headwarp::model: the template-warping IOMM (train, synthesise, save/load, evaluate) and
# corpus files. nlohmann-json is private to this module.
headwarp_add_library(model
  SOURCES training_options.cpp events.cpp fitting.cpp heldout.cpp training.cpp
          state_selector.cpp gmm_selector.cpp logistic_selector.cpp synthesis.cpp logistic.cpp
          model_io.cpp corpus.cpp evaluate.cpp folds.cpp adapt.cpp
  PUBLIC_DEPS headwarp::core headwarp::gmm headwarp::motion headwarp::features
  PRIVATE_DEPS headwarp::eval nlohmann_json::nlohmann_json)
target_compile_definitions(headwarp_model PRIVATE
  HEADWARP_MODEL_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_evaluation.py")
