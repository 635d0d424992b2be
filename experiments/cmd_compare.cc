#include "experiments/commands.h"
namespace ddtune { void register_compare(CLI::App&, Commands&) {} }
