#!/usr/bin/env bash
# The referee page is tested in a real headless browser: Debian's chromium, driven through its
# chromedriver. `make test` runs this first, so the README's two commands are all the set-up a
# user needs: it installs both packages when they are missing (as root with apt-get, or through
# `sudo -n` where that works without a password), and otherwise stops at once with the command
# to run. CHROMIUM and CHROMEDRIVER name the paths the tests use (tests/test_referee_page.py).
set -euo pipefail
chromium=${CHROMIUM:-/usr/bin/chromium}
chromedriver=${CHROMEDRIVER:-/usr/bin/chromedriver}
[ -x "$chromium" ] && [ -x "$chromedriver" ] && exit 0

packages="chromium chromium-driver"
advice="sudo apt-get update && sudo apt-get install -y $packages"
if ! command -v apt-get >/dev/null; then
  echo "error: the referee page tests need $chromium and $chromedriver; this machine has no apt-get:" \
       "install Chromium and its chromedriver there, then run make test again" >&2
  exit 1
fi
if [ "$(id -u)" -eq 0 ]; then
  as_root=()
elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
  as_root=(sudo -n)
else
  echo "error: the referee page tests need Debian's $packages, which are missing, and installing them" \
       "needs root; run: $advice" >&2
  exit 1
fi
echo "make test: installing Debian's $packages for the referee page tests (apt-get)" >&2
export DEBIAN_FRONTEND=noninteractive
# the package lists may be missing or stale on a fresh machine: update once when the install fails
"${as_root[@]}" apt-get install -y -q $packages >/dev/null 2>&1 \
  || { "${as_root[@]}" apt-get update -q >/dev/null && "${as_root[@]}" apt-get install -y -q $packages >/dev/null; }
if ! [ -x "$chromium" ] || ! [ -x "$chromedriver" ]; then
  echo "error: apt-get installed $packages but $chromium or $chromedriver is still missing" >&2
  exit 1
fi
