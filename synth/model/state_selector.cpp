#include "synth/model/state_selector.h"

namespace headwarp::model {

std::unique_ptr<StateSelector> MakeStateSelector(StateSelectorKind kind) {
  switch (kind) {
    case StateSelectorKind::kGmm:
      return MakeGmmSelector();
    case StateSelectorKind::kLogistic:
      return MakeLogisticSelector();
  }
  HW_CHECK(false) << "state selector " << static_cast<int>(kind);
  return nullptr;
}

}  // namespace headwarp::model
