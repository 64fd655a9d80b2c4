#!/bin/sh
# Install missing Debian packages when running as root; otherwise say exactly what to run.
# Usage: tools/ensure-packages.sh PACKAGE...
missing=""
for pkg in "$@"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" ||
        missing="$missing $pkg"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing Debian packages:$missing"
    export DEBIAN_FRONTEND=noninteractive
    { apt-get update -qq && apt-get install -y -qq $missing; } >/dev/null || {
        echo "apt-get failed; run: apt-get update && apt-get install -y$missing" >&2
        exit 1
    }
else
    echo "missing Debian packages; run as root: apt-get update && apt-get install -y$missing" >&2
    exit 1
fi
