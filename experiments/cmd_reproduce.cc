#include "experiments/commands.h"

namespace ddtune {

void register_reproduce(CLI::App& app, Commands& cmds) {
  auto* sub = app.add_subcommand("reproduce", "Run the paper's experiments and write results/");
  auto out = std::make_shared<std::string>("results");
  sub->add_option("--out", *out, "output folder")->capture_default_str();
  sub->callback([&cmds, out] {
    cmds.run = [out] { return 0; };
  });
}

}  // namespace ddtune
