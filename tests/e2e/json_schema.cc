#include "json_schema.h"

#include <initializer_list>
#include <map>
#include <string>
#include <utility>

namespace embert::e2e {
namespace {

enum class T { kString, kInt, kNumber, kBool, kObject, kArray };

bool Is(const nlohmann::json& v, T t) {
  switch (t) {
    case T::kString:
      return v.is_string();
    case T::kInt:
      return v.is_number_integer();
    case T::kNumber:
      return v.is_number();
    case T::kBool:
      return v.is_boolean();
    case T::kObject:
      return v.is_object();
    case T::kArray:
      return v.is_array();
  }
  return false;
}

// every listed key present with its type
std::string Require(const nlohmann::json& j, const std::string& where,
                    std::initializer_list<std::pair<const char*, T>> fields) {
  if (!j.is_object()) return where + " is not an object";
  for (const auto& [key, type] : fields) {
    if (!j.contains(key)) return where + "." + key + " is missing";
    if (!Is(j[key], type)) return where + "." + key + " has the wrong type: " + j[key].dump();
  }
  return "";
}

std::string Rate(const nlohmann::json& j, const std::string& where, const char* key) {
  const double v = j[key].get<double>();
  if (v < 0 || v > 1) return where + "." + key + " is outside [0, 1]";
  return "";
}

// Adds up a {"key": positive count} object into *sum; an error names the bad key.
std::string SumCounts(const nlohmann::json& counts, const std::string& where, int* sum) {
  *sum = 0;
  for (const auto& [key, count] : counts.items()) {
    if (!count.is_number_integer() || count.get<int>() <= 0)
      return where + "." + key + " is not a positive count";
    *sum += count.get<int>();
  }
  return "";
}

std::string Aggregate(const nlohmann::json& j, const std::string& where) {
  std::string e = Require(j, where,
                          {{"episodes", T::kInt},
                           {"success_rate", T::kNumber},
                           {"gc_rate", T::kNumber},
                           {"plw_sr", T::kNumber},
                           {"plw_gc", T::kNumber},
                           {"mean_steps", T::kNumber}});
  for (const char* k : {"success_rate", "gc_rate", "plw_sr", "plw_gc"}) {
    if (e.empty()) e = Rate(j, where, k);
  }
  return e;
}

}  // namespace

std::string ValidateEvalJson(const nlohmann::json& j) {
  std::string e = Require(j, "eval",
                          {{"split", T::kString},
                           {"agent", T::kString},
                           {"policy", T::kString},
                           {"annotations", T::kString},
                           {"tasks", T::kInt},
                           {"by_task_type", T::kObject},
                           {"episodes_detail", T::kArray},
                           {"failed_actions", T::kObject},
                           {"revisions", T::kObject},
                           {"revision_details", T::kObject},
                           {"steps_per_s", T::kNumber},
                           {"time_ms_per_step", T::kObject}});
  if (e.empty()) e = Aggregate(j, "eval");
  if (!e.empty()) return e;
  if (j["agent"] != "model" && j["agent"] != "expert") return "eval.agent is not model|expert";
  if (j["annotations"] != "all" && j["annotations"] != "first") return "eval.annotations is not all|first";
  if (j["tasks"].get<int>() > j["episodes"].get<int>() + j["errors"].get<int>()) {
    return "eval.tasks > episodes";
  }
  int sum = 0;
  for (const auto& [type, row] : j["by_task_type"].items()) {
    if (e.empty()) e = Aggregate(row, "by_task_type." + type);
    if (e.empty()) sum += row["episodes"].get<int>();
  }
  if (!e.empty()) return e;
  if (sum != j["episodes"].get<int>()) return "by_task_type episodes do not add up to episodes";
  int failures = 0, failed = 0;        // over the episodes, and by action and reason
  std::map<std::string, int> revised;  // steps revised by each rule, over the episodes
  int by_rule = 0, by_detail = 0;
  if (e = SumCounts(j["failed_actions"], "failed_actions", &failed); !e.empty()) return e;
  if (e = SumCounts(j["revisions"], "revisions", &by_rule); !e.empty()) return e;
  if (e = SumCounts(j["revision_details"], "revision_details", &by_detail); !e.empty()) return e;
  // a step a rule revised twice counts once by rule, twice by detail
  if (by_detail < by_rule) return "revision_details add up to less than revisions";
  for (const auto& d : j["episodes_detail"]) {
    if (d.contains("error")) continue;
    e = Require(d, "episodes_detail[]",
                {{"task", T::kString},
                 {"annotation", T::kInt},
                 {"success", T::kBool},
                 {"gc_met", T::kInt},
                 {"gc_total", T::kInt},
                 {"steps", T::kInt},
                 {"expert_steps", T::kInt},
                 {"failures", T::kInt},
                 {"end_reason", T::kString},
                 {"revisions", T::kObject}});
    if (!e.empty()) return e;
    const std::string end = d["end_reason"];
    if (end != "stop" && end != "max_steps" && end != "max_failures") {
      return "episodes_detail[].end_reason = " + end;
    }
    if (d["gc_met"].get<int>() > d["gc_total"].get<int>()) return "gc_met > gc_total";
    if (d["success"].get<bool>() != (d["gc_met"] == d["gc_total"])) {
      return "success disagrees with gc_met == gc_total for " + d["task"].get<std::string>();
    }
    failures += d["failures"].get<int>();
    for (const auto& [rule, count] : d["revisions"].items()) revised[rule] += count.get<int>();
  }
  for (const auto& [rule, count] : j["revisions"].items()) {
    if (revised[rule] != count.get<int>()) {
      return "revisions." + rule + " = " + std::to_string(count.get<int>()) +
             ", episodes_detail[].revisions." + rule + " add up to " + std::to_string(revised[rule]);
    }
    revised.erase(rule);
  }
  for (const auto& [rule, count] : revised) {
    if (count != 0) return "episodes_detail[].revisions." + rule + " is not in revisions";
  }
  if (failed != failures) {
    return "failed_actions add up to " + std::to_string(failed) + ", episodes_detail[].failures to " +
           std::to_string(failures);
  }
  for (const char* k : {"simulator", "rendering_perception", "model", "rpc_client"}) {
    if (!j["time_ms_per_step"].contains(k)) return std::string("time_ms_per_step.") + k + " is missing";
  }
  return "";
}

std::string ValidateTrajectoryJson(const nlohmann::json& j) {
  std::string e = Require(j, "trajectory.json",
                          {{"task", T::kString},
                           {"annotation", T::kInt},
                           {"agent", T::kString},
                           {"task_type", T::kString},
                           {"goal", T::kString},
                           {"instructions", T::kArray},
                           {"success", T::kBool},
                           {"gc_met", T::kInt},
                           {"gc_total", T::kInt},
                           {"steps", T::kInt},
                           {"expert_steps", T::kInt},
                           {"failures", T::kInt},
                           {"end_reason", T::kString},
                           {"trajectory", T::kArray}});
  if (!e.empty()) return e;
  int k = 0;
  for (const auto& s : j["trajectory"]) {
    e = Require(s, "trajectory[]",
                {{"step", T::kInt},
                 {"action", T::kString},
                 {"view", T::kInt},
                 {"detection", T::kInt},
                 {"box", T::kArray},
                 {"object_prob", T::kNumber},
                 {"object_logit", T::kNumber},
                 {"nav_view", T::kInt},
                 {"nav_target", T::kString},
                 {"candidates", T::kArray},
                 {"instruction_index", T::kInt},
                 {"instruction", T::kString},
                 {"revisions", T::kArray},
                 {"success", T::kBool},
                 {"failure", T::kString},
                 {"target", T::kString}});
    if (!e.empty()) return e;
    if (s["step"].get<int>() != k++) return "trajectory[].step is not 0, 1, 2, ...";
    if (s["box"].size() != 4) return "trajectory[].box does not have 4 numbers";
  }
  // Acts = steps, plus the Stop when the agent stopped
  const int acts = static_cast<int>(j["trajectory"].size());
  const int expected = j["steps"].get<int>() + (j["end_reason"] == "stop" ? 1 : 0);
  if (acts != expected) return "trajectory length does not match steps and end_reason";
  return "";
}

}  // namespace embert::e2e
