#!/bin/sh
# Makes a test CA, armgw's certificate and one client certificate per role, for
# trying armgw and `armctl --connect` (not for flight: the CA key lies beside them).
#
#   deploy/make-test-certs.sh OUT [NAME_OR_ADDRESS...]
#
# NAME_OR_ADDRESS: what `armctl --connect tls/HOST:PORT` will say as HOST; each goes
# into armgw's certificate (default: localhost 127.0.0.1). Writes
#   OUT/ca.pem OUT/ca.key          the CA
#   OUT/gateway/                   armgw --tls-dir (ca.pem cert.pem key.pem), CN armgw
#   OUT/monitor/ OUT/operator/ OUT/safety/
#                                  armctl --tls-dir per role, CN ground-monitor,
#                                  ground-operator, crew-safety
#   OUT/roles.toml                 armgw --roles: those names and their roles
set -eu
[ $# -ge 1 ] || { echo "usage: $0 OUT [NAME_OR_ADDRESS...]" >&2; exit 2; }
out=$1
shift
[ $# -ge 1 ] || set -- localhost 127.0.0.1
command -v openssl >/dev/null || { echo "$0: needs openssl (Debian: apt-get install openssl)" >&2; exit 1; }
mkdir -p "$out"
umask 077
days=30

key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

key "$out/ca.key"
openssl req -x509 -new -key "$out/ca.key" -sha256 -days $days -subj "/CN=inchworm test CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out "$out/ca.pem"

# issue DIR CN EXTENDED_KEY_USAGE [SUBJECT_ALT_NAMES]
issue() {
    dir=$out/$1
    mkdir -p "$dir"
    key "$dir/key.pem"
    openssl req -new -key "$dir/key.pem" -subj "/CN=$2" -out "$dir/req.csr"
    ext=$dir/ext.cnf
    {
        echo "basicConstraints=critical,CA:FALSE"
        echo "keyUsage=critical,digitalSignature"
        echo "extendedKeyUsage=$3"
        [ -z "${4:-}" ] || echo "subjectAltName=$4"
    } >"$ext"
    openssl x509 -req -in "$dir/req.csr" -CA "$out/ca.pem" -CAkey "$out/ca.key" \
        -CAcreateserial -days $days -sha256 -extfile "$ext" -out "$dir/cert.pem" 2>/dev/null
    cp "$out/ca.pem" "$dir/ca.pem"
    rm -f "$dir/req.csr" "$ext"
}

san=""
for name in "$@"; do
    case $name in
        *:*) entry="IP:$name" ;;        # IPv6
        *[!0-9.]*) entry="DNS:$name" ;;
        *) entry="IP:$name" ;;          # IPv4
    esac
    san="${san:+$san,}$entry"
done

issue gateway armgw serverAuth "$san"
issue monitor ground-monitor clientAuth
issue operator ground-operator clientAuth
issue safety crew-safety clientAuth

cat >"$out/roles.toml" <<ROLES
# armgw --roles: certificate common names per role.
monitor = ["ground-monitor"]
operator = ["ground-operator"]
safety = ["crew-safety"]
ROLES
echo "$out: CA, gateway (for $*), monitor, operator, safety, roles.toml"
