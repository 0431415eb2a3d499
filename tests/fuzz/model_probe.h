// A step of a loaded model on a fixed panorama (one detection a view), for
// the targets that end with a model or a session built from untrusted bytes.
#ifndef EMBERT_TESTS_FUZZ_MODEL_PROBE_H_
#define EMBERT_TESTS_FUZZ_MODEL_PROBE_H_

#include "embert/model/model.h"

namespace embert::fuzz {

// Steps `session` once; a step that succeeds must give finite outputs
// (FUZZ_CHECK). Returns the step's status.
absl::Status ProbeStep(const model::Model& model, model::Session& session);

}  // namespace embert::fuzz

#endif  // EMBERT_TESTS_FUZZ_MODEL_PROBE_H_
