#!/usr/bin/env bash
# make test-browser: Debian's chromium at /usr/bin/chromium (or $SCDEPTH_CHROMIUM), installed
# with apt-get when missing and we are root. Idempotent: a no-op when chromium is there.
# Never `playwright install` (it downloads its own browser, which fails on these machines).
set -euo pipefail
CHROMIUM="${SCDEPTH_CHROMIUM:-/usr/bin/chromium}"
if [ -x "$CHROMIUM" ] && "$CHROMIUM" --version >/dev/null 2>&1; then
    echo "chromium: $("$CHROMIUM" --version)"
    exit 0
fi
if [ "$CHROMIUM" = /usr/bin/chromium ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "chromium: not found, installing Debian's package (apt-get install -y chromium) ..."
    if DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/tmp/scdepth-apt-chromium.log 2>&1 \
        || { DEBIAN_FRONTEND=noninteractive apt-get update -q >>/tmp/scdepth-apt-chromium.log 2>&1 \
             && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >>/tmp/scdepth-apt-chromium.log 2>&1; }; then
        echo "chromium: $("$CHROMIUM" --version)"
        exit 0
    fi
    tail -n 20 /tmp/scdepth-apt-chromium.log >&2 || true
    echo "error: could not install chromium with apt-get (log above, /tmp/scdepth-apt-chromium.log)." >&2
else
    echo "error: chromium not found at $CHROMIUM, and it cannot be installed from here (needs root and apt-get)." >&2
fi
cat >&2 <<'MSG'
The browser test needs a chromium binary. On Debian/Ubuntu: sudo apt-get update && sudo apt-get install -y chromium
(Ubuntu's package may be a snap; any chromium works: SCDEPTH_CHROMIUM=/path/to/chromium make test-browser).
Do not run `playwright install`.
MSG
exit 1
