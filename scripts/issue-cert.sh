#!/usr/bin/env bash
# Issues one person's or machine's client certificate for a role, signed by the CA that
# scripts/make-certs.sh made, with a common name of its own so that it can be revoked alone:
#   issue-cert.sh DIR ROLE NAME      ->  DIR/ROLE-NAME.{key,crt}, CN = ROLE:NAME
# ROLE is one of executor, planner, robot, operator, viewer; NAME is letters, digits, `.`,
# `_` or `-`. The router admits the identity once its access-control list names it (add
# "ROLE:NAME" to that role's `cert_common_names` in config/secure/router.json5 and restart
# the router); removing the name and restarting the router revokes it (docs/SECURITY.md).
set -euo pipefail
DIR="${1:?usage: issue-cert.sh DIR ROLE NAME}"
ROLE="${2:?usage: issue-cert.sh DIR ROLE NAME}"
NAME="${3:?usage: issue-cert.sh DIR ROLE NAME}"
case "$ROLE" in
  executor | planner | robot | operator | viewer) ;;
  *) echo "issue-cert: unknown role \`$ROLE\` (executor, planner, robot, operator, viewer)" >&2
     exit 2 ;;
esac
if ! [[ "$NAME" =~ ^[A-Za-z0-9._-]{1,64}$ ]]; then
  echo "issue-cert: name \`$NAME\` is not 1-64 letters, digits, '.', '_' or '-'" >&2
  exit 2
fi
cd "$DIR"
[ -f ca.key ] || { echo "issue-cert: no ca.key in $DIR (make it with make-certs.sh)" >&2; exit 2; }
out="$ROLE-$NAME"
openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
  -subj "/CN=$ROLE:$NAME" -keyout "$out.key" -out "$out.csr" 2>/dev/null
printf 'extendedKeyUsage=clientAuth\n' > "$out.ext"
openssl x509 -req -in "$out.csr" -CA ca.crt -CAkey ca.key -CAcreateserial -days 825 \
  -extfile "$out.ext" -out "$out.crt" 2>/dev/null
rm -f "$out.csr" "$out.ext"
chmod 600 "$out.key"
echo "issue-cert: $DIR/$out.{key,crt}, CN $ROLE:$NAME; add \"$ROLE:$NAME\" to the router's ACL"
