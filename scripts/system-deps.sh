#!/bin/sh
# System packages the optional pieces need, installed when missing and we are root with apt-get
# (fresh CI machines); otherwise this says what is missing.
#   libtbb12            ecospy (the ecos importer)
#   xvfb, xauth         a virtual screen for the Rerun viewer's headless screenshot test
#   mesa-vulkan-drivers the viewer's software Vulkan renderer (llvmpipe)
missing=""
ldconfig -p 2>/dev/null | grep -q 'libtbb.so.12' || missing="$missing libtbb12"
command -v xvfb-run >/dev/null 2>&1 || missing="$missing xvfb"
command -v xauth >/dev/null 2>&1 || missing="$missing xauth"
ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || missing="$missing mesa-vulkan-drivers"
[ -z "$missing" ] && exit 0
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing:$missing"
    apt-get update -qq >/dev/null 2>&1
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null 2>&1 || echo "warning: could not install$missing"
else
    echo "note: missing system packages:$missing (apt-get install$missing); some tests need them"
fi
exit 0
