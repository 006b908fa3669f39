#!/usr/bin/env bash
# Debian's Slurm and munge for tests/test_slurm.py, which brings up a private
# single-node cluster of its own (its own config, key, spool and ports under a
# temporary folder; nothing under /etc is used). Installed only as root where
# apt-get works and PARSPH_SKIP_APT is not 1; otherwise that test is skipped
# with a one-line reason. Never fails the build.
PKGS="slurm-wlm munge"
say() { printf '[slurm] %s\n' "$*"; }
if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null; then
  exit 0
fi
if [ "${PARSPH_SKIP_APT:-0}" = 1 ] || [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
  say "not installing $PKGS (needs root and apt-get): the real-Slurm test will be skipped"
  exit 0
fi
say "installing $PKGS for the real-Slurm test"
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -qq --no-install-recommends $PKGS >/dev/null 2>&1; then
  apt-get update -qq >/dev/null 2>&1 || true
  apt-get install -y -qq --no-install-recommends $PKGS >/dev/null 2>&1 \
    || say "apt-get could not install $PKGS: the real-Slurm test will be skipped"
fi
exit 0
