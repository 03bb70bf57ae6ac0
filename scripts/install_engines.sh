#!/usr/bin/env bash
# Install the external engines from Debian when they are missing: LIGGGHTS (package liggghts) and
# YADE (package yade, used as a module from /usr/bin/python3). As root this runs apt-get (with one
# `apt-get update` first); otherwise it prints the exact command and carries on, so that what does
# not need the engines still runs. Exit status 0 either way; `make test` then fails loudly in the
# engine tests if an engine is still missing. Engines from the package registry (LAMMPS: the lammps
# and mpich wheels) are the `engines` extra of pyproject.toml, installed into .venv by `make setup`.
set -u
missing=()
command -v liggghts >/dev/null 2>&1 || missing+=(liggghts)
ls /usr/lib/*/yade*/py/yade/__init__.py >/dev/null 2>&1 || missing+=(yade)
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = "0" ]; then
  echo "installing ${missing[*]} from Debian (apt-get) ..."
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >/dev/null && apt-get install -y -qq "${missing[@]}" >/dev/null \
    || { echo "apt-get install ${missing[*]} failed" >&2; exit 1; }
else
  echo "missing engines: ${missing[*]}; install them with: sudo apt-get install -y ${missing[*]}" >&2
fi
exit 0
