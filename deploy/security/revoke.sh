#!/usr/bin/env bash
# Revokes identities of the lab's DDS Security folder (docs/deployment.md, "Revoking an identity"):
# adds each one's certificate to the identity CA's revocation list and writes the new list,
# DIR/identity_crl.pem. Copy that file to every lab host (beside identity_ca.pem); a service takes
# it when it starts. From then on a service with the new list refuses the revoked identity's
# handshakes, and the revoked identity itself, holding the list, cannot start.
#
# Usage: deploy/security/revoke.sh DIR IDENTITY [IDENTITY ...]
#   DIR holds a PKI made by make-pki.sh with its private/ folder (the identity CA's key).
# To let an identity back in, make it a new certificate (a new key, signed by the identity CA);
# a revoked certificate stays revoked.
set -euo pipefail

usage() {
  sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
}
[ $# -ge 2 ] || usage
dir="$1"
shift
command -v openssl > /dev/null || { echo "revoke.sh: openssl is missing (apt-get install openssl)" >&2; exit 1; }
cnf="$dir/private/ca/ca.cnf"
[ -f "$cnf" ] || { echo "revoke.sh: $cnf does not exist (a folder of make-pki.sh, with its private/ part?)" >&2; exit 2; }
export AIRHOCKEY_PKI_DIR="$dir"
for identity in "$@"; do
  cert="$dir/identities/$identity/cert.pem"
  [ -f "$cert" ] || { echo "revoke.sh: no identity '$identity' ($cert does not exist)" >&2; exit 2; }
  serial="$(openssl x509 -in "$cert" -noout -serial | cut -d= -f2)"
  if grep -q "^R.*[[:space:]]$serial[[:space:]]" "$dir/private/ca/index.txt"; then
    echo "revoke.sh: $identity (serial $serial) is revoked already"
    continue
  fi
  openssl ca -config "$cnf" -revoke "$cert" 2> /dev/null
  echo "revoke.sh: revoked $identity (serial $serial)"
done
umask 022
openssl ca -config "$cnf" -gencrl -out "$dir/identity_crl.pem.new" 2> /dev/null
mv "$dir/identity_crl.pem.new" "$dir/identity_crl.pem"
revoked="$(grep -c '^R' "$dir/private/ca/index.txt" || true)"
echo "revoke.sh: $dir/identity_crl.pem lists $revoked revoked certificate(s); copy it to every lab host"
