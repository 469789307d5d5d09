#!/usr/bin/env bash
# Generates the TLS material of a PACC deployment: one certificate authority and one
# certificate + private key per identity, for Zenoh's mutual TLS (deploy/zenoh/*-tls.json5).
#
#   deploy/gen-certs.sh [OUT_DIR] [IDENTITY[:SAN,SAN,...]]...
#
# OUT_DIR      default deploy/certs (ignored by git: never commit keys)
# IDENTITY     the certificate's common name, which is what acl-router-tls.json5 matches:
#              router, sim, leader, recorder, agent-<robot id>
# SAN          a host name or IP address the identity is reached at (the subjectAltName that
#              a connecting process checks): the router's and every listening peer's host.
#              The identity's own name is always added as a DNS name.
#
# Without identities: router, sim and leader on host-a (plus localhost / 127.0.0.1),
# recorder, agent-0 .. agent-3 (localhost / 127.0.0.1). Example for the README's layout:
#
#   deploy/gen-certs.sh /tmp/pacc-certs router:host-a,10.0.0.1 sim:host-a,10.0.0.1 \
#       leader:host-a,10.0.0.1 agent-1:host-b,10.0.0.2 agent-2:host-c,10.0.0.3
#
# Writes OUT_DIR/ca.pem (install on every host), OUT_DIR/ca-key.pem (keep it off the robots:
# it signs new identities), and OUT_DIR/<identity>.pem + OUT_DIR/<identity>-key.pem (install
# on the identity's host only, mode 600). An existing CA in OUT_DIR is reused, so identities
# can be added later without re-issuing the others; an existing identity is re-issued.
# Keys: ECDSA P-256. Validity: CA 10 years, identities 825 days.
set -euo pipefail

if ! command -v openssl >/dev/null 2>&1; then
  echo "error: openssl not found. Install it: apt-get install openssl (Debian/Ubuntu)" >&2
  exit 2
fi

out="${1:-deploy/certs}"
if [ "$#" -gt 0 ]; then shift; fi
if [ "$#" -eq 0 ]; then
  set -- router:host-a,localhost,127.0.0.1 sim:host-a,localhost,127.0.0.1 \
    leader:host-a,localhost,127.0.0.1 recorder agent-0:localhost,127.0.0.1 \
    agent-1:localhost,127.0.0.1 agent-2:localhost,127.0.0.1 agent-3:localhost,127.0.0.1
fi

mkdir -p "$out"
chmod 700 "$out"
umask 077

newkey() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

if [ -f "$out/ca.pem" ] && [ -f "$out/ca-key.pem" ]; then
  echo "reusing the CA in $out/ca.pem"
else
  newkey "$out/ca-key.pem"
  openssl req -x509 -new -key "$out/ca-key.pem" -sha256 -days 3650 -subj "/CN=PACC CA" \
    -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out "$out/ca.pem"
  echo "CA: $out/ca.pem"
fi

is_ip() { [[ "$1" =~ ^[0-9]+\.[0-9]+\.[0-9]+\.[0-9]+$ || "$1" == *:* ]]; }

for spec in "$@"; do
  name="${spec%%:*}"
  sans=""
  if [[ "$spec" == *:* ]]; then sans="${spec#*:}"; fi
  if ! [[ "$name" =~ ^[A-Za-z0-9][A-Za-z0-9.-]*$ ]]; then
    echo "error: identity '$name': letters, digits, '.' and '-' only" >&2
    exit 2
  fi
  alt="DNS:$name"
  IFS=',' read -r -a entries <<<"$sans"
  for e in "${entries[@]}"; do
    [ -z "$e" ] && continue
    if is_ip "$e"; then alt="$alt,IP:$e"; else alt="$alt,DNS:$e"; fi
  done
  ext="$(mktemp)"
  trap 'rm -f "$ext"' EXIT
  cat >"$ext" <<EXT
basicConstraints=critical,CA:FALSE
keyUsage=critical,digitalSignature
extendedKeyUsage=serverAuth,clientAuth
subjectAltName=$alt
EXT
  newkey "$out/$name-key.pem"
  openssl req -new -key "$out/$name-key.pem" -subj "/CN=$name" -out "$out/$name.csr"
  openssl x509 -req -in "$out/$name.csr" -CA "$out/ca.pem" -CAkey "$out/ca-key.pem" \
    -set_serial "0x$(openssl rand -hex 16)" -days 825 -sha256 -extfile "$ext" \
    -out "$out/$name.pem" 2>/dev/null
  rm -f "$out/$name.csr" "$ext"
  chmod 644 "$out/$name.pem"
  openssl verify -CAfile "$out/ca.pem" "$out/$name.pem" >/dev/null
  echo "$name: $out/$name.pem $out/$name-key.pem ($alt)"
done
chmod 644 "$out/ca.pem"
