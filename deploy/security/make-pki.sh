#!/usr/bin/env bash
# Makes the lab's DDS Security folder (docs/deployment.md, "DDS Security"):
#   OUT/identity_ca.pem, OUT/permissions_ca.pem   the two CAs (ECDSA prime256v1), every host needs both
#   OUT/governance.xml, OUT/governance.p7s        the governance, signed by the permissions CA
#   OUT/identities/<identity>/cert.pem, key.pem   one certificate per identity, signed by the identity CA
#   OUT/identities/<identity>/permissions.p7s     its permissions (from the access table), signed
#   OUT/identity_crl.pem                          the identity CA's revocation list (empty at first;
#                                                 deploy/security/revoke.sh adds to it); every host needs it
#   OUT/private/{identity_ca,permissions_ca}.key  the CAs' keys: keep them off the lab hosts
#   OUT/private/ca/                               the identity CA's record of revocations (openssl ca)
# The documents come from `airhockey security documents` (the access table in
# common/dds/include/dds/access.hpp); the subjects are "/C=DE/O=AirHockeyLab/CN=<identity>".
#
# Usage: deploy/security/make-pki.sh OUT [--days N] [--domains MIN-MAX] [--test-identities]
#   --days N           validity of the CAs, certificates and permissions (default 3650)
#   --domains MIN-MAX  the domain ids the governance and permissions cover (default 0-232)
#   --test-identities  also the tests' identities (test_agent, safety_client)
# Environment: AIRHOCKEY_BIN_DIR (default: build/bin of this checkout, else `airhockey` on PATH).
# A host then runs its services with the secure profile and its part of the folder:
#   AIRHOCKEY_DDS_SECURITY_DIR=OUT airhockey-safety --dds-participant airhockey.participant.secure ...
set -euo pipefail

usage() {
  sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
}
[ $# -ge 1 ] || usage
out="$1"
shift
days=3650
doc_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --days) days="$2"; shift 2 ;;
    --domains) doc_args+=(--domains "$2"); shift 2 ;;
    --test-identities) doc_args+=(--test-identities); shift ;;
    *) echo "make-pki.sh: unknown option '$1'" >&2; usage ;;
  esac
done
[[ "$days" =~ ^[0-9]+$ ]] && [ "$days" -ge 1 ] || { echo "make-pki.sh: --days must be a positive integer" >&2; exit 2; }

root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="${AIRHOCKEY_BIN_DIR:-$root/build/bin}"
if [ -x "$bin/airhockey-security" ]; then
  security=("$bin/airhockey-security")
elif command -v airhockey-security > /dev/null; then
  security=(airhockey-security)
else
  echo "make-pki.sh: airhockey-security not found (build the project, or set AIRHOCKEY_BIN_DIR)" >&2
  exit 1
fi
command -v openssl > /dev/null || { echo "make-pki.sh: openssl is missing (apt-get install openssl)" >&2; exit 1; }

if [ -e "$out/identity_ca.pem" ] || [ -e "$out/permissions_ca.pem" ]; then
  echo "make-pki.sh: $out already holds a PKI; remove it first (a new CA invalidates every certificate)" >&2
  exit 2
fi

umask 077
mkdir -p "$out/private"
not_before="$(date -u -d "-1 day" +%Y-%m-%dT%H:%M:%S)"  # a day back: clocks of the lab hosts differ
not_after="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)"
"${security[@]}" documents --out "$out" --not-before "$not_before" --not-after "$not_after" "${doc_args[@]}"

subject_prefix="/C=DE/O=AirHockeyLab"
make_ca() {  # name, common name
  openssl ecparam -name prime256v1 -genkey -noout -out "$out/private/$1.key"
  openssl req -x509 -new -key "$out/private/$1.key" -subj "$subject_prefix/CN=$2" -days "$days" -sha256 \
    -out "$out/$1.pem"
}
make_ca identity_ca "AirHockeyLab Identity CA"
make_ca permissions_ca "AirHockeyLab Permissions CA"

sign() {  # document -> S/MIME signed by the permissions CA
  openssl smime -sign -text -in "$1" -out "$2" -signer "$out/permissions_ca.pem" -inkey "$out/private/permissions_ca.key"
}
sign "$out/governance.xml" "$out/governance.p7s"

# The revocation list: openssl ca's database of the identity CA, and a list valid as long as the
# CA (a list past its next update fails every handshake, so it must not lapse before the CA).
mkdir -p "$out/private/ca"
: > "$out/private/ca/index.txt"
echo 1000 > "$out/private/ca/crlnumber"
cat > "$out/private/ca/ca.cnf" << CNF
# openssl ca of the identity CA's revocation list (make-pki.sh, revoke.sh); AIRHOCKEY_PKI_DIR is
# the security folder.
[ ca ]
default_ca = identity_ca
[ identity_ca ]
dir = \$ENV::AIRHOCKEY_PKI_DIR
database = \$dir/private/ca/index.txt
crlnumber = \$dir/private/ca/crlnumber
certificate = \$dir/identity_ca.pem
private_key = \$dir/private/identity_ca.key
default_md = sha256
default_crl_days = $days
CNF
AIRHOCKEY_PKI_DIR="$out" openssl ca -config "$out/private/ca/ca.cnf" -gencrl -out "$out/identity_crl.pem" 2> /dev/null

count=0
while read -r name subject; do
  dir="$out/identities/$name"
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/key.pem"
  openssl req -new -key "$dir/key.pem" -subj "$subject" -out "$dir/cert.csr"
  openssl x509 -req -in "$dir/cert.csr" -CA "$out/identity_ca.pem" -CAkey "$out/private/identity_ca.key" \
    -CAcreateserial -CAserial "$out/private/identity_ca.srl" -days "$days" -sha256 -out "$dir/cert.pem" 2> /dev/null
  rm -f "$dir/cert.csr"
  sign "$dir/permissions.xml" "$dir/permissions.p7s"
  count=$((count + 1))
done < "$out/identities.txt"
# Certificates and documents readable by all; private keys by their owner only (copy a host's
# identities to it and chown them to the services' user); the CA keys stay private.
chmod -R go+rX "$out"
find "$out/identities" -name key.pem -exec chmod 600 {} +
chmod -R go-rwx "$out/private"
echo "make-pki.sh: $count identities in $out (valid until $not_after UTC)"
