#!/usr/bin/env bash
# Test set-up: headless Chromium and its WebDriver from Debian's packages (chromium,
# chromium-driver), for the operator station's browser test (tests/usv_bringup/test_operator_page.py).
# Idempotent: nothing to do when both are on PATH. Installs with apt-get as root (CI) or through
# passwordless sudo; otherwise says so, and the browser test fails with that reason.
set -uo pipefail
have() { command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; }
have && exit 0
SUDO=()
if [[ $(id -u) != 0 ]]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then SUDO=(sudo -n); else
    echo "[setup] not root and no passwordless sudo: cannot install chromium (browser test fails)" >&2
    exit 0
  fi
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "[setup] no apt-get: cannot install chromium (browser test fails)" >&2
  exit 0
fi
echo "[setup] installing chromium and chromium-driver (Debian packages) for the browser test" >&2
(
  flock 9
  have || {
    export DEBIAN_FRONTEND=noninteractive
    "${SUDO[@]}" apt-get update -qq &&
      "${SUDO[@]}" apt-get install -y -qq --no-install-recommends chromium chromium-driver
  } >/tmp/usv-browser-setup.log 2>&1 || tail -n 20 /tmp/usv-browser-setup.log >&2
) 9>/tmp/usv-browser-setup.lock
have || echo "[setup] chromium/chromedriver still missing (see above): the browser test fails" >&2
exit 0
