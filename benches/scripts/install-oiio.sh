#!/usr/bin/env bash
# Installs OpenImageIO's development files (Debian's libopenimageio-dev, 2.4 on
# bookworm) and pkg-config, so that the filter study
# (`cargo bench -p vtex-benches --bench filters`) times OpenImageIO's
# TextureSystem beside vtex in the same run. Nothing else needs it.
set -euo pipefail
sudo_cmd=""; [ "$(id -u)" = 0 ] || sudo_cmd="sudo"
$sudo_cmd apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends \
    libopenimageio-dev pkg-config g++
pkg-config --modversion OpenImageIO
