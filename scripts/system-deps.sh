#!/usr/bin/env bash
# System packages the tests need, from Debian: PostgreSQL (a real server for the
# storage and server tests), chromium (the browser tests) and openssl (the HTTPS
# test's certificate). Installed with
# apt-get when missing and when run as root; otherwise it says what to install.
set -euo pipefail
missing=()
ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || missing+=(postgresql)
[ -x /usr/bin/chromium ] || missing+=(chromium)
command -v openssl >/dev/null 2>&1 || missing+=(openssl)
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" != 0 ]; then
  echo "system-deps.sh: please install: apt-get install -y ${missing[*]}" >&2
  exit 0
fi
echo "system-deps.sh: installing ${missing[*]} with apt-get" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get install -y -q "${missing[@]}" >&2 || { apt-get update -q >&2 && apt-get install -y -q "${missing[@]}" >&2; }
