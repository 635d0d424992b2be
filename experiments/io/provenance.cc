#include "experiments/io/provenance.h"

#include "experiments/config/config.h"
#include "experiments/io/output_set.h"

#ifndef DDTUNE_VERSION
#error "DDTUNE_VERSION is set by CMakeLists.txt for this file"
#endif

namespace ddtune {

const char* ddtune_version() { return DDTUNE_VERSION; }

nlohmann::ordered_json provenance(const std::string& output, const Config* cfg, std::optional<std::uint64_t> seed) {
  nlohmann::ordered_json p;
  p["ddtune_version"] = DDTUNE_VERSION;
  p["output"] = output;
  p["config_hash"] = cfg ? nlohmann::ordered_json("fnv1a64:" + fnv1a64_hex(cfg->resolved.dump()))
                         : nlohmann::ordered_json(nullptr);
  p["seed"] = seed ? nlohmann::ordered_json(*seed) : nlohmann::ordered_json(nullptr);
  return p;
}

}  // namespace ddtune
