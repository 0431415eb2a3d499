// Fuzz target for what the daemons read at start-up: embertd's JSON config
// (server/config.h, then Validate) and the tokens file both daemons take
// (rpc/auth.h). Every input goes to both. An accepted config dumps to JSON
// that parses back to the same dump.
#include "embert/rpc/auth.h"
#include "embert/server/config.h"
#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto config = embert::server::ParseServerConfigJson(text);
  if (config.ok()) {
    (void)config->Validate();
    const std::string dump = embert::server::ServerConfigToJson(*config);
    auto again = embert::server::ParseServerConfigJson(dump);
    FUZZ_CHECK(again.ok(), "the dump of an accepted config is refused: %s",
               again.status().ToString().c_str());
    FUZZ_CHECK(embert::server::ServerConfigToJson(*again) == dump, "the dump does not round-trip");
  }
  auto tokens = embert::rpc::ParseTokensFile(text, "fuzz");
  if (tokens.ok()) {
    for (const embert::rpc::TenantToken& t : *tokens) {
      FUZZ_CHECK(!t.name.empty() && t.name.size() <= embert::rpc::kMaxTenantName, "tenant name of %zu bytes",
                 t.name.size());
      FUZZ_CHECK(t.sha256_hex.size() == 64, "digest of %zu digits", t.sha256_hex.size());
    }
  }
  return 0;
}
