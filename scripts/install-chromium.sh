#!/usr/bin/env bash
# The browser tests drive the distribution's Chromium (never a browser downloaded by a test tool).
# Installs Debian's `chromium` package when /usr/bin/chromium is missing; a no-op otherwise.
set -euo pipefail
if command -v chromium >/dev/null 2>&1; then
    exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-chromium: no chromium on PATH and no apt-get to install it; install your distribution's chromium package" >&2
    exit 1
fi
as_root=()
if [ "$(id -u)" != 0 ]; then
    as_root=(sudo -n)
fi
echo "install-chromium: installing Debian's chromium for the browser tests" >&2
"${as_root[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${as_root[@]}" apt-get install -y -qq --no-install-recommends chromium >/dev/null
