#!/bin/sh
# System libraries the optional importers need: ecospy loads Debian's libtbb12.
# Installs it when missing and we are root with apt-get (fresh CI machines); otherwise says so.
if ldconfig -p 2>/dev/null | grep -q 'libtbb.so.12'; then
    exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing libtbb12 (for ecospy)"
    apt-get update -qq >/dev/null 2>&1
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtbb12 >/dev/null 2>&1 || echo "warning: could not install libtbb12"
else
    echo "note: libtbb12 is missing (apt-get install libtbb12); the ecos importer test will fail without it"
fi
exit 0
