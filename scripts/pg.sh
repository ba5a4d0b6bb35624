#!/usr/bin/env bash
# Starts a throwaway PostgreSQL 15 on 127.0.0.1 for tests and development, and prints its URL.
# Usage: scripts/pg.sh [PORT] [DATA_DIR]   (defaults 55432, /tmp/gs-pg)
# Idempotent: a server already running on that data dir is reused. As root it runs the server
# as the postgres user (initdb refuses root); trust auth, loopback only, and TLS only: a
# throwaway CA (DATA_DIR/data/root.crt) signs a certificate for 127.0.0.1 / localhost, and
# plaintext TCP connections are refused (so every client proves it speaks TLS; verify with
# ?sslmode=verify-full&sslrootcert=DATA_DIR/data/root.crt).
set -euo pipefail

PORT="${1:-55432}"
DIR="${2:-/tmp/gs-pg}"
BIN="${PG_BIN:-/usr/lib/postgresql/15/bin}"
DATA="$DIR/data"
LOG="$DIR/log"

if [ ! -x "$BIN/pg_ctl" ]; then
    echo "pg.sh: $BIN/pg_ctl not found (apt-get install -y postgresql)" >&2
    exit 1
fi

as_pg() {
    if [ "$(id -u)" = 0 ]; then
        su postgres -s /bin/bash -c "$*"
    else
        bash -c "$*"
    fi
}

mkdir -p "$DIR"
if [ "$(id -u)" = 0 ]; then
    chown postgres:postgres "$DIR"
fi

if [ ! -f "$DATA/PG_VERSION" ]; then
    as_pg "'$BIN/initdb' -D '$DATA' -U postgres --auth=trust -E UTF8 --locale=C.UTF-8" >/dev/null
    as_pg "cd '$DATA' && \
        openssl req -new -x509 -days 30 -nodes -subj '/CN=groundstation test CA' \
            -keyout root.key -out root.crt && \
        openssl req -new -nodes -subj /CN=localhost -keyout server.key -out server.csr && \
        printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\nbasicConstraints=CA:FALSE\n' > san.ext && \
        openssl x509 -req -days 30 -in server.csr -CA root.crt -CAkey root.key \
            -CAcreateserial -extfile san.ext -out server.crt && \
        chmod 600 server.key root.key" >/dev/null 2>&1
    cat > "$DATA/pg_hba.conf" <<'HBA'
local     all all              trust
hostssl   all all 127.0.0.1/32 trust
hostnossl all all 127.0.0.1/32 reject
HBA
    if [ "$(id -u)" = 0 ]; then
        chown postgres:postgres "$DATA/pg_hba.conf"
    fi
fi

if ! as_pg "'$BIN/pg_ctl' -D '$DATA' status" >/dev/null 2>&1; then
    # fsync stays on: the durability tests kill the service, not the database, but a throwaway
    # server should still behave like a real one.
    as_pg "'$BIN/pg_ctl' -D '$DATA' -l '$LOG' -w -t 30 \
        -o \"-p $PORT -k '$DIR' -c listen_addresses=127.0.0.1 -c max_connections=300 -c ssl=on\" start" >/dev/null
fi

echo "postgres://postgres@127.0.0.1:$PORT/postgres"
