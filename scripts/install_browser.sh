#!/bin/sh
# Debian's headless Chromium and its WebDriver, for the test that loads report.html in a
# real browser (tests/check/test_report_html.py). Exit 0: /usr/bin/chromium and
# /usr/bin/chromedriver are there. Otherwise one line on stderr saying why not (the test
# skips with that line), exit 1. apt's own output goes to a log, so the test's output
# stays one line whatever apt prints.
set -u

CHROMIUM=/usr/bin/chromium
DRIVER=/usr/bin/chromedriver

have() { [ -x "$CHROMIUM" ] && [ -x "$DRIVER" ]; }
fail() { echo "install_browser: $*" >&2; exit 1; }
# apt's last error line from the log, for the one line fail prints
last_error() { grep -E '^(E|W):' "$LOG" | tail -n 1 | tr -d '\r'; }

have && exit 0

command -v apt-get >/dev/null 2>&1 || fail "no apt-get on this machine: install chromium and chromium-driver yourself"
if [ "$(id -u)" -eq 0 ]; then
    SUDO=""
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    SUDO="sudo -n"
else
    fail "installing chromium needs root (or password-less sudo)"
fi

LOG=$(mktemp "${TMPDIR:-/tmp}/install_browser.XXXXXX.log") || fail "cannot create a log file"
export DEBIAN_FRONTEND=noninteractive
# Recommends left out: they pull in a desktop's worth of packages (upower, udev, mesa) that
# a headless --disable-gpu browser never uses; fonts come in through fontconfig's Depends.
install() {
    $SUDO apt-get install -y -qq --no-install-recommends chromium chromium-driver >>"$LOG" 2>&1
}
# The package lists are refreshed only when the install fails with the ones there: a
# fresh container has none, a stale one names versions the mirror no longer has.
if ! install; then
    $SUDO apt-get update -qq >>"$LOG" 2>&1 || fail "apt-get update failed (no network to Debian's mirrors?): $(last_error) (log: $LOG)"
    install || fail "apt-get install chromium chromium-driver failed: $(last_error) (log: $LOG)"
fi
have || fail "apt-get installed chromium but $CHROMIUM or $DRIVER is missing (log: $LOG)"
rm -f "$LOG"
exit 0
