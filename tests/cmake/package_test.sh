#!/usr/bin/env bash
# lyap used from a user's project, both ways docs/adding-a-system.md gives:
#   install: `cmake --install` of this build into a prefix, then the Duffing example
#            (docs/examples) configured, built and run out of the tree with find_package(lyap);
#   subproject: a project that add_subdirectory()s lyap's source and the example, configured
#            and the example's translation unit compiled (include paths and definitions
#            resolved from the subproject; building all of lyap again would take minutes).
# usage: package_test.sh install|subproject BUILD_DIR SOURCE_DIR WORK_DIR
set -euo pipefail
mode=$1 build=$2 source=$3 work=$4
rm -rf "$work"
mkdir -p "$work"
case "$mode" in
  install)
    cmake --install "$build" --prefix "$work/prefix" >/dev/null
    test -f "$work/prefix/include/lyap/cli/lyap_cli.h"
    test -f "$work/prefix/lib/cmake/lyap/lyapConfig.cmake"
    cmake -S "$source/docs/examples" -B "$work/example" -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
    cmake --build "$work/example" -j2 >/dev/null
    systems=$("$work/example/lyap_with_duffing" systems)  # not piped into grep -q: SIGPIPE
    grep -q '^duffing' <<<"$systems"
    "$work/example/lyap_with_duffing" --version
    echo "install: the out-of-tree example built and lists duffing"
    ;;
  subproject)
    cmake -S "$source/tests/cmake/subproject" -B "$work/sub" -DLYAP_SOURCE="$source" >/dev/null
    test ! -e "$work/sub/lyap/tests"  # lyap's own tests and bench are off as a subproject
    make -C "$work/sub/duffing" duffing_main.o >/dev/null
    echo "subproject: configured and the example compiled"
    ;;
  *) echo "unknown mode '$mode'" >&2; exit 2 ;;
esac
