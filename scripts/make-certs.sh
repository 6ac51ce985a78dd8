#!/usr/bin/env bash
# Makes a test CA and one TLS certificate per role for the secure profile (config/secure/):
#   make-certs.sh DIR [HOST ...]
# DIR/ca.{key,crt}; DIR/<role>.{key,crt} for router, executor, planner, robot, operator,
# viewer, CN = the role. Certificates per purpose: only the router's is a server
# certificate (extendedKeyUsage serverAuth) and names the hosts it is reached by (each HOST,
# and localhost, 127.0.0.1); the others are client certificates only (clientAuth, no names),
# so no role's key can pose as the router (TLS clients refuse a server certificate without
# serverAuth or without the name they connect to). openssl from Debian. Test keys: make real
# ones on the robot and keep ca.key off it (docs/SECURITY.md says how to rotate them).
set -euo pipefail
DIR="${1:?usage: make-certs.sh DIR [HOST ...]}"
shift
mkdir -p "$DIR"
cd "$DIR"
days=825
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days "$days" \
  -subj "/CN=rearrange test CA" -keyout ca.key -out ca.crt 2>/dev/null
san="DNS:localhost,IP:127.0.0.1"
for h in "$@"; do
  if [[ "$h" =~ ^[0-9.]+$ ]]; then san="$san,IP:$h"; else san="$san,DNS:$h"; fi
done
for role in router executor planner robot operator viewer; do
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -subj "/CN=$role" -keyout "$role.key" -out "$role.csr" 2>/dev/null
  if [ "$role" = router ]; then
    printf 'subjectAltName=%s\nextendedKeyUsage=serverAuth\n' "$san" > "$role.ext"
  else
    printf 'extendedKeyUsage=clientAuth\n' > "$role.ext"
  fi
  openssl x509 -req -in "$role.csr" -CA ca.crt -CAkey ca.key -CAcreateserial -days "$days" \
    -extfile "$role.ext" -out "$role.crt" 2>/dev/null
  rm -f "$role.csr" "$role.ext"
done
chmod 600 ./*.key
echo "make-certs: CA and certificates for router executor planner robot operator viewer in $DIR"
