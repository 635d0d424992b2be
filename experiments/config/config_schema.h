// Documents derived from the field tables (core/base/fields.h, core/target_fields.h) and the metric table
// (cost/metric_table.h): docs/config.schema.json, docs/metrics.schema.json and
// the field tables of docs/CONFIG.md. `ddtune schema --write docs` rewrites
// them; tests/experiments/test_schema.cc fails when the committed files differ
// from what this code generates.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace ddtune {

/// JSON Schema (draft 2020-12) of a configuration file as written: every key
/// of every section with its type, range, default and description. No key is
/// marked required, since `base` and `tune`'s defaults may supply any section;
/// the descriptions say which keys the merged document must have.
nlohmann::ordered_json config_schema();

/// The `provenance` object of every output (experiments/io/provenance.h); the
/// hand-maintained output schemas in docs/ hold the same (a test checks).
nlohmann::ordered_json provenance_schema();

/// JSON Schema of metrics.json (and of every "metrics" object in the outputs).
nlohmann::ordered_json metrics_schema();

/// The generated Markdown tables of docs/CONFIG.md, by block name ("robot",
/// "motor", "controller", "simulation", "initial_state", "target", "metrics").
std::vector<std::pair<std::string, std::string>> config_md_blocks();

/// `text` (docs/CONFIG.md) with each block between "<!-- generated: NAME -->"
/// and "<!-- end generated: NAME -->" replaced by config_md_blocks(). Throws
/// std::runtime_error when a marker is missing.
std::string update_config_md(const std::string& text);

/// Every generated document as (file name under docs/, content), CONFIG.md
/// updated from `config_md` (the current text).
std::vector<std::pair<std::string, std::string>> generated_docs(const std::string& config_md);

}  // namespace ddtune
