// A front end of one's own: lyap's built-in systems plus the Duffing oscillator, with the
// whole lyap command line (train, verify, systems) unchanged.
#include "cli/lyap_cli.h"
#include "duffing_system.h"

int main(int argc, char** argv) {
  lyap::SystemRegistry registry = lyap::SystemRegistry::WithBuiltins();
  registry.Add(duffing::Duffing::Entry());
  return lyap::RunLyapCli(registry, argc, argv);
}
