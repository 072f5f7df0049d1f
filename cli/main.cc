#include "cli/lyap_cli.h"

int main(int argc, char** argv) {
  return lyap::RunLyapCli(lyap::SystemRegistry::WithBuiltins(), argc, argv);
}
