#!/usr/bin/env bash
# Quick start 1: install what is missing (Debian 12), build, and start the
# service on 127.0.0.1:8080 with its SQLite file under ./var (the default,
# ./var/tumbler.db). Extra arguments go to `tumbler serve` (e.g. --workers 2).
# Stop it with Ctrl-C (SIGTERM/SIGINT drain running jobs, then exit 0).
set -euo pipefail
cd "$(dirname "$0")/.."
. deploy/lib.sh

need_packages "${TUMBLER_BUILD_PACKAGES[@]}"
mkdir -p build var
build_tumbler tumbler
exec ./build/tumbler serve "$@"
