// embertd: serves the EmBERT model over gRPC.
#include <cstdio>

#include "CLI/CLI.hpp"
#include "embert/version.h"

int main(int argc, char** argv) {
  CLI::App app{"embertd: EmBERT inference server"};
  app.set_version_flag("--version", std::string("embertd ") + EMBERT_VERSION_STRING);
  CLI11_PARSE(app, argc, argv);
  std::fputs(app.help().c_str(), stdout);
  return 0;
}
