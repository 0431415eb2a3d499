// Test helper: a daemon's command line, given as strings, parsed by its CLI11 app.
#ifndef EMBERT_TESTS_RPC_COMMAND_LINE_H_
#define EMBERT_TESTS_RPC_COMMAND_LINE_H_

#include <string>
#include <vector>

#include "CLI/CLI.hpp"

namespace embert::testing {

// Parses {program, args...} with `app`; CLI11's errors are thrown as CLI11 throws them.
inline void ParseCommandLine(CLI::App& app, const char* program, const std::vector<std::string>& args) {
  std::vector<const char*> argv = {program};
  for (const std::string& a : args) argv.push_back(a.c_str());
  app.parse(static_cast<int>(argv.size()), const_cast<char**>(argv.data()));
}

}  // namespace embert::testing

#endif  // EMBERT_TESTS_RPC_COMMAND_LINE_H_
