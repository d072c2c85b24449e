#!/usr/bin/env bash
# The project's test command (README): installs what the tests need, then runs the whole
# workspace's tests in release mode (numerics make debug builds crawl).
set -euo pipefail
cd "$(dirname "$0")/.."
# The report test renders the HTML report in headless Chromium (Debian package `chromium`).
# A missing browser must fail the run loudly, never skip: install it, and stop if that fails.
if ! command -v chromium >/dev/null 2>&1; then
  echo "installing chromium for the report rendering test ..."
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  elif command -v sudo >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
    sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  fi
  command -v chromium >/dev/null 2>&1 || { echo "error: chromium is required by the report test and could not be installed" >&2; exit 1; }
fi
cargo test --release --workspace
