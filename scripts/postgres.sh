#!/usr/bin/env bash
# A throwaway PostgreSQL cluster for tests, from the Debian package binaries.
#
#   eval "$(bash scripts/postgres.sh start)"   # a new cluster in a temporary folder;
#                                              # exports TEST_POSTGRES_URL and TEST_POSTGRES_DIR
#   bash scripts/postgres.sh start DIR         # create the cluster in DIR, or restart it (same port)
#   bash scripts/postgres.sh stop DIR          # stop it, keeping its data
#   bash scripts/postgres.sh destroy DIR       # stop it and delete DIR
#
# The server listens on 127.0.0.1 on a free port (password authentication) and on
# a unix socket inside DIR; durability is off (fsync) because the data are thrown
# away. initdb refuses to run as root, so as root the server runs as the
# `postgres` user (DIR must then be reachable by that user: the default
# temporary folder is). PostgreSQL is installed with apt-get when it is missing.
# stdout carries only the `export NAME=value` lines; progress goes to stderr.
set -euo pipefail

say() { echo "postgres.sh: $*" >&2; }
die() { say "error: $*"; exit 1; }

find_bindir() {
  local dir
  dir=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1 || true)
  [ -n "$dir" ] && [ -x "$dir/initdb" ] && echo "$dir"
}

ensure_installed() {
  BINDIR=$(find_bindir || true)
  if [ -z "$BINDIR" ]; then
    [ "$(id -u)" = 0 ] || die "PostgreSQL is not installed (apt-get install -y postgresql, as root)"
    say "installing PostgreSQL with apt-get"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q postgresql >&2 \
      || { apt-get update -q >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q postgresql >&2; } \
      || die "apt-get install postgresql failed"
    BINDIR=$(find_bindir) || die "no /usr/lib/postgresql/*/bin/initdb after installing"
  fi
}

# Run a command as the owner of the cluster (postgres when we are root).
as_owner() {
  if [ "$(id -u)" = 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi
}

# A TCP port nobody listens on (bash's /dev/tcp: a refused connection means free), below
# the kernel's ephemeral range: ports there are handed out at any moment to outgoing
# connections and to servers bound to port 0 (the tests' viser and uvicorn servers), and
# one taken between this probe and the server's start (or while a test has the server
# stopped) made the start fail with "Address already in use".
free_port() {
  local port low=32768 high
  read -r low high < /proc/sys/net/ipv4/ip_local_port_range 2>/dev/null || true
  [ "$low" -gt 11000 ] || low=65000  # no room below: take what is above 10000
  for _ in $(seq 1 50); do
    port=$((10000 + RANDOM % (low - 10000)))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then echo "$port"; return 0; fi
  done
  die "no free TCP port found"
}

print_exports() {
  echo "export TEST_POSTGRES_URL=$(cat "$DIR/url")"
  echo "export TEST_POSTGRES_DIR=$DIR"
}

create_cluster() {
  local password port
  [ "$(id -u)" = 0 ] && chown postgres: "$DIR"
  as_owner test -w "$DIR" || die "$DIR is not writable by the server's user ($(as_owner id -un))"
  password=$(od -An -tx1 -N16 /dev/urandom | tr -d ' \n')
  printf '%s\n' "$password" > "$DIR/pwfile"
  [ "$(id -u)" = 0 ] && chown postgres: "$DIR/pwfile"
  chmod 600 "$DIR/pwfile"
  as_owner "$BINDIR/initdb" -D "$DIR/data" -U postgres --pwfile="$DIR/pwfile" \
    --auth-local=trust --auth-host=scram-sha-256 -E UTF8 --locale=C --no-sync >"$DIR/initdb.log" 2>&1 \
    || { cat "$DIR/initdb.log" >&2; die "initdb failed"; }
  rm -f "$DIR/pwfile"
  port=$(free_port)
  as_owner tee -a "$DIR/data/postgresql.conf" >/dev/null <<EOF
# throwaway test cluster (scripts/postgres.sh)
listen_addresses = '127.0.0.1'
port = $port
unix_socket_directories = '$DIR'
fsync = off
synchronous_commit = off
full_page_writes = off
max_connections = 200
EOF
  echo "postgresql://postgres:$password@127.0.0.1:$port/postgres" > "$DIR/url"
  chmod 600 "$DIR/url"
}

start() {
  if [ -z "${DIR:-}" ]; then
    DIR=$(mktemp -d "${TMPDIR:-/tmp}/teleop-study-pg.XXXXXX")
  fi
  mkdir -p "$DIR"
  DIR=$(cd "$DIR" && pwd)
  [ -f "$DIR/data/PG_VERSION" ] || create_cluster
  if ! as_owner "$BINDIR/pg_ctl" -D "$DIR/data" status >/dev/null 2>&1; then
    as_owner "$BINDIR/pg_ctl" -D "$DIR/data" -l "$DIR/server.log" -w -t 60 start >&2 \
      || { tail -n 20 "$DIR/server.log" >&2 || true; die "the server in $DIR did not start"; }
  fi
  say "PostgreSQL running in $DIR"
  print_exports
}

stop() {
  [ -n "${DIR:-}" ] || die "usage: $0 stop DIR"
  [ -f "$DIR/data/PG_VERSION" ] || die "$DIR holds no cluster"
  if as_owner "$BINDIR/pg_ctl" -D "$DIR/data" status >/dev/null 2>&1; then
    as_owner "$BINDIR/pg_ctl" -D "$DIR/data" -m fast -w -t 60 stop >&2
  fi
}

command=${1:-start}
DIR=${2:-}
ensure_installed
case "$command" in
  start) start ;;
  stop) stop ;;
  destroy) stop; rm -rf "$DIR" ;;
  *) die "unknown command '$command' (start, stop or destroy)" ;;
esac
