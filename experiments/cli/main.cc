// The ddtune command line. Only this file and experiments/ talk to the outside
// world (files, stdout, stderr, exit codes); see docs/INTERFACE.md.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <omp.h>

#include "core/rollout.h"
#include "experiments/cli/commands.h"
#include "experiments/config/config.h"
#include "experiments/io/interrupt.h"
#include "experiments/io/output.h"
#ifdef DDTUNE_MPI
#include "tuner/mpi/mpi_runner.h"
#endif

namespace {

constexpr int kExitBadInput = 2;
constexpr int kExitFailure = 1;

}  // namespace

int main(int argc, char** argv) {
  using namespace ddtune;
  install_signal_handling();  // first: every thread started later inherits the blocked signals
#ifdef DDTUNE_MPI
  // Under mpirun: rank 0 runs the command, the other ranks serve its batches
  // (tuner/mpi/mpi_runner.h). Without a launcher this does nothing.
  mpi::Session mpi_session(argc, argv);
  if (mpi_session.active() && mpi_session.rank() != 0) return mpi_session.serve();
#endif
  CLI::App app{"ddtune: simulate a differential-drive robot under the Zangina et al. nonlinear PID controller,\n"
               "tune its six gains and report how the cost depends on them."};
  app.set_version_flag("--version", std::string("ddtune ") + DDTUNE_VERSION);
  app.require_subcommand(1);

  Commands cmds;
  register_commands(app, cmds);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "error: command line: %s (see ddtune --help)\n", e.what());
    return kExitBadInput;
  }
  try {
    (void)source_date_epoch();  // a bad value is named before any work
    EvalContext ctx;  // evaluations here; under mpirun, spread over the ranks
#ifdef DDTUNE_MPI
    ctx = mpi_session.context();
#endif
    return cmds.run(ctx);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "error: %s: %s\n", e.where().c_str(), e.message().c_str());
    return kExitBadInput;
  } catch (const Interrupted& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return kExitInterrupted;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitFailure;
  }
}
