#!/usr/bin/env bash
# Makes a test PKI for DDS Security (OMG DDS Security 1.1, Cyclone DDS builtin plugins) with openssl:
# one CA, three identities, a signed governance document and signed permissions per identity.
#
# Usage: scripts/make-security.sh OUT_DIR [--days N] [--force]
#   --days N   certificates and permissions are valid for N days from now (default 365)
#   --force    replace an existing OUT_DIR (otherwise an existing complete set is kept as is and
#              any other non-empty OUT_DIR is refused)
#
# Layout (docs/security.md explains every file):
#   OUT_DIR/ca.pem              CA certificate: identity CA and permissions CA of the domain
#   OUT_DIR/ca-key.pem          CA private key (0600; signs new identities; keep it off the robots)
#   OUT_DIR/governance.xml      domain and topic rules, readable copy
#   OUT_DIR/governance.p7s      the same, S/MIME-signed by the CA (what participants load)
#   OUT_DIR/<identity>/cert.pem         identity certificate, signed by the CA
#   OUT_DIR/<identity>/key.pem          identity private key (EC P-256, 0600, unencrypted)
#   OUT_DIR/<identity>/permissions.xml  grants of this identity, readable copy
#   OUT_DIR/<identity>/permissions.p7s  the same, S/MIME-signed by the CA
# Identities (subject "/O=StaMo/CN=<identity>"):
#   planner  `stamo serve`: subscribes rq/stamo/planRequest; publishes rr/stamo/planReply and
#            stamo/serviceStatus
#   client   `stamo request`, PlanClient: publishes rq/stamo/planRequest; subscribes
#            rr/stamo/planReply and stamo/serviceStatus
#   monitor  `stamo status`: subscribes stamo/serviceStatus only (read-only)
# Use one identity directory per process: `stamo serve --security OUT_DIR/planner`; the CA and
# the governance are taken from the identity directory's parent.
# Governance: unauthenticated participants are refused, join access control on, discovery and
# liveliness encrypted; the three topics with read and write access control, metadata
# (submessages) and data encrypted (AES-GCM). Domains 0-230. Every other topic is refused.
set -euo pipefail

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
die() { echo "make-security.sh: error: $*" >&2; exit 2; }

out="" days=365 force=0
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --days) [ $# -ge 2 ] || die "missing value after --days"; days="$2"; shift 2 ;;
    --force) force=1; shift ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *) [ -z "$out" ] || die "more than one OUT_DIR ('$out' and '$1')"; out="$1"; shift ;;
  esac
done
[ -n "$out" ] || { usage >&2; die "missing OUT_DIR"; }
[[ "$days" =~ ^[0-9]+$ ]] && [ "$days" -ge 1 ] && [ "$days" -le 36500 ] || die "--days must be 1..36500, got '$days'"
command -v openssl >/dev/null || die "openssl not found (scripts/install-deps.sh installs it)"

identities=(planner client monitor)
req_t="rq/stamo/planRequest" rep_t="rr/stamo/planReply" st_t="stamo/serviceStatus"

complete() {
  local d="$1" f
  for f in ca.pem ca-key.pem governance.p7s; do [ -s "$d/$f" ] || return 1; done
  for i in "${identities[@]}"; do
    for f in cert.pem key.pem permissions.p7s; do [ -s "$d/$i/$f" ] || return 1; done
  done
}

if [ -e "$out" ] && [ "$force" = 0 ]; then
  [ -d "$out" ] || die "'$out' exists and is not a directory"
  if complete "$out"; then
    echo "make-security.sh: '$out' already holds a complete set; nothing changed (--force to remake it)"
    exit 0
  fi
  [ -z "$(ls -A "$out")" ] || die "'$out' is not empty and not a complete set; refusing to overwrite (--force to replace it)"
fi
if [ -e "$out" ] && [ "$force" = 1 ] && [ -n "$(ls -A "$out" 2>/dev/null)" ] && [ ! -e "$out/ca.pem" ]; then
  die "'$out' is not empty and holds no ca.pem: not a make-security.sh directory; refusing to replace it"
fi

parent="$(dirname "$out")"
mkdir -p "$parent"
tmp="$(mktemp -d "$parent/.make-security.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
umask 077

# A private openssl config, so the system's openssl.cnf does not change the certificates.
cat >"$tmp/openssl.cnf" <<'EOF'
[ req ]
distinguished_name = dn
prompt = no
[ dn ]
[ ca_ext ]
basicConstraints = critical, CA:TRUE
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash
[ id_ext ]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature, keyAgreement
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
EOF
export OPENSSL_CONF="$tmp/openssl.cnf"
ossl() { openssl "$@" 2>"$tmp/openssl.err" || { cat "$tmp/openssl.err" >&2; die "openssl $1 failed"; }; }
serial() { echo "0x$(openssl rand -hex 12)"; }

# The CA (identity CA and permissions CA).
ossl req -x509 -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 -days "$days" \
  -subj "/O=StaMo/CN=stamo-test-ca" -config "$tmp/openssl.cnf" -extensions ca_ext -set_serial "$(serial)" \
  -keyout "$tmp/ca-key.pem" -out "$tmp/ca.pem"

sign() {  # sign XML_IN P7S_OUT: S/MIME (text) signature by the CA, as the access control plugin reads it
  ossl smime -sign -text -in "$1" -out "$2" -signer "$tmp/ca.pem" -inkey "$tmp/ca-key.pem"
}

# Governance: one domain rule for domains 0-230, one topic rule per service topic.
topic_rule() {
  cat <<EOF
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
EOF
}
{
  cat <<'EOF'
<?xml version="1.0" encoding="utf-8"?>
<!-- StaMo Planner DDS governance (scripts/make-security.sh). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
EOF
  topic_rule "$req_t"
  topic_rule "$rep_t"
  topic_rule "$st_t"
  cat <<'EOF'
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
} >"$tmp/governance.xml"
sign "$tmp/governance.xml" "$tmp/governance.p7s"

not_before="$(date -u -d '-1 hour' +%Y-%m-%dT%H:%M:%S)"
not_after="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)"
topics() { local t; for t in "$@"; do echo "            <topic>$t</topic>"; done; }
rule() {  # rule publish|subscribe TOPIC...
  local kind="$1"; shift
  [ $# -gt 0 ] || return 0
  echo "        <$kind>"
  echo "          <topics>"
  topics "$@"
  echo "          </topics>"
  echo "          <partitions><partition>*</partition></partitions>"
  echo "        </$kind>"
}
permissions() {  # permissions NAME "PUBLISHED..." "SUBSCRIBED..."
  local name="$1" pub="$2" sub="$3"
  cat <<EOF
<?xml version="1.0" encoding="utf-8"?>
<!-- StaMo Planner DDS permissions of identity '$name' (scripts/make-security.sh). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="stamo_$name">
      <subject_name>O=StaMo,CN=$name</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
EOF
  # shellcheck disable=SC2086
  rule publish $pub
  # shellcheck disable=SC2086
  rule subscribe $sub
  cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
}

for id in "${identities[@]}"; do
  d="$tmp/$id"
  mkdir -p "$d"
  ossl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -subj "/O=StaMo/CN=$id" -config "$tmp/openssl.cnf" -keyout "$d/key.pem" -out "$tmp/$id.csr"
  ossl x509 -req -in "$tmp/$id.csr" -CA "$tmp/ca.pem" -CAkey "$tmp/ca-key.pem" -set_serial "$(serial)" \
    -days "$days" -sha256 -extfile "$tmp/openssl.cnf" -extensions id_ext -out "$d/cert.pem"
  case "$id" in
    planner) pub="$rep_t $st_t"; sub="$req_t" ;;
    client)  pub="$req_t";       sub="$rep_t $st_t" ;;
    monitor) pub="";             sub="$st_t" ;;
  esac
  permissions "$id" "$pub" "$sub" >"$d/permissions.xml"
  sign "$d/permissions.xml" "$d/permissions.p7s"
  ossl verify -CAfile "$tmp/ca.pem" "$d/cert.pem" >/dev/null
done
rm -f "$tmp"/*.csr "$tmp/openssl.cnf" "$tmp/openssl.err"
# Certificates, signed documents and directories are public; keys stay 0600.
chmod 755 "$tmp" "$tmp"/*/
chmod 644 "$tmp"/*.pem "$tmp"/*.xml "$tmp"/*.p7s "$tmp"/*/cert.pem "$tmp"/*/permissions.*
chmod 600 "$tmp/ca-key.pem" "$tmp"/*/key.pem

if [ -e "$out" ]; then rm -rf "$out"; fi
mv "$tmp" "$out"
trap - EXIT
echo "make-security.sh: wrote CA, governance and identities (${identities[*]}) to '$out' (valid $days days)"
