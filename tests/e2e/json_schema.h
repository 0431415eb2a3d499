// The documented JSON outputs of the embert client (docs/api.md), checked
// field by field: each validator returns "" or what is wrong.
#ifndef EMBERT_TESTS_E2E_JSON_SCHEMA_H_
#define EMBERT_TESTS_E2E_JSON_SCHEMA_H_

#include <string>

#include "nlohmann/json.hpp"

namespace embert::e2e {

// `embert eval --json`
std::string ValidateEvalJson(const nlohmann::json& j);
// `embert run --json` and a recording's trajectory.json
std::string ValidateTrajectoryJson(const nlohmann::json& j);

}  // namespace embert::e2e

#endif  // EMBERT_TESTS_E2E_JSON_SCHEMA_H_
