// `ddtune schema`: the documents derived from the field and metric tables
// (experiments/config/config_schema.h). Without options it prints the configuration's
// JSON Schema; `--write DIR` rewrites DIR/config.schema.json,
// DIR/metrics.schema.json and the generated tables of DIR/CONFIG.md.
#include <cstdio>
#include <fstream>
#include <sstream>

#include "experiments/cli/commands.h"
#include "experiments/config/config.h"
#include "experiments/config/config_schema.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"

namespace ddtune {

void register_schema(CLI::App& app, Commands& cmds) {
  struct Opts : CommonOptions {
    std::string dir;
  };
  auto o = std::make_shared<Opts>();
  auto* sub = register_command(
      app, cmds, "schema",
      "Print the configuration's JSON Schema, or with --write DIR regenerate DIR/config.schema.json, "
      "DIR/metrics.schema.json and the field tables of DIR/CONFIG.md (DIR is docs/ in the repository)",
      kNoSharedOptions, o, [](const Opts& o) {
        if (o.dir.empty()) {
          std::printf("%s\n", config_schema().dump(2).c_str());
          return 0;
        }
        const std::filesystem::path config_md = std::filesystem::path(o.dir) / "CONFIG.md";
        std::ifstream in(config_md);
        if (!in) throw ConfigError("--write", "no CONFIG.md in " + o.dir);
        std::stringstream text;
        text << in.rdbuf();
        std::vector<std::pair<std::filesystem::path, std::string>> files;
        for (const auto& [name, content] : generated_docs(text.str()))
          files.emplace_back(std::filesystem::path(o.dir) / name, content);
        write_files_atomic(files);
        for (const auto& f : files) std::fprintf(stderr, "schema: wrote %s\n", f.first.string().c_str());
        return 0;
      });
  sub->add_option("--write", o->dir, "folder holding CONFIG.md (the repository's docs/)");
}

}  // namespace ddtune
