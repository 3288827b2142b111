#!/usr/bin/env bash
# Makes DDS Security credentials for teleop nodes (Cyclone DDS 0.10 builtin plugins: PKI-DH
# authentication, permissions access control, AES-GCM cryptography).
#
#   deploy/security/make-credentials.sh [options] DIR [NAME...]
#
# NAME defaults to "master slave netem" (the roles; dds.security.identity: auto picks the role's
# name). Writes
#   DIR/ca.pem                   identity CA and permissions CA (one self-signed EC P-256 CA)
#   DIR/private/ca.key           its key: keep it off the nodes
#   DIR/governance.xml, .p7s     domain rules (signed by the CA)
#   DIR/NAME/cert.pem, key.pem   the identity (subject CN=NAME,O=teleop)
#   DIR/NAME/permissions.xml, .p7s  what NAME may publish and subscribe (signed by the CA)
# A DIR that already holds a CA is reused: run again with new names to add identities
# (e.g. one with other topics: --topics other_topic DIR visitor). Existing identities are kept.
#
# Options:
#   --topics "T..."      topics NAME may publish and subscribe
#                        (default: teleop_state teleop_control teleop_netem_stats)
#   --partitions "P..."  partitions (default: "teleop/*", i.e. every run's partitions)
#   --domains MIN-MAX    DDS domain ids the governance and permissions cover (default 0-230, the most DDS Security allows)
#   --days N             validity of certificates and permissions (default 3650)
#   --org ORG            O= of the subjects (default teleop)
set -euo pipefail

topics="teleop_state teleop_control teleop_netem_stats"
partitions="teleop/*"
domains="0-230"
days=3650
org="teleop"
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 2; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --topics) topics="$2"; shift 2 ;;
    --partitions) partitions="$2"; shift 2 ;;
    --domains) domains="$2"; shift 2 ;;
    --days) days="$2"; shift 2 ;;
    --org) org="$2"; shift 2 ;;
    -h|--help) usage ;;
    --) shift; break ;;
    -*) echo "make-credentials.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
[[ $# -ge 1 ]] || usage
dir="$1"; shift
names=("$@")
[[ ${#names[@]} -gt 0 ]] || names=(master slave netem)
[[ "$domains" =~ ^([0-9]+)-([0-9]+)$ ]] || { echo "make-credentials.sh: --domains wants MIN-MAX, got '$domains'" >&2; exit 2; }
dmin="${BASH_REMATCH[1]}"; dmax="${BASH_REMATCH[2]}"
(( dmin <= dmax && dmax <= 230 )) || { echo "make-credentials.sh: --domains must lie within 0-230 (DDS Security), got '$domains'" >&2; exit 2; }
[[ "$days" =~ ^[0-9]+$ ]] || { echo "make-credentials.sh: --days wants a number, got '$days'" >&2; exit 2; }
for n in "${names[@]}"; do
  # The name becomes a directory, a CN and an XML attribute: keep it plain.
  [[ "$n" =~ ^[A-Za-z0-9_.-]+$ ]] || { echo "make-credentials.sh: bad identity name '$n'" >&2; exit 2; }
done
command -v openssl >/dev/null || { echo "make-credentials.sh: openssl not found" >&2; exit 2; }

mkdir -p "$dir/private"
chmod 700 "$dir/private"
ca_key="$dir/private/ca.key"
ca="$dir/ca.pem"

sign() {  # S/MIME, as the access control plugin expects (verified against PermissionsCA)
  openssl smime -sign -in "$1" -text -out "$2" -signer "$ca" -inkey "$ca_key"
}

if [[ ! -f "$ca_key" || ! -f "$ca" ]]; then
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$ca_key" 2>/dev/null
  chmod 600 "$ca_key"
  openssl req -x509 -new -key "$ca_key" -out "$ca" -days "$days" -subj "/O=$org/CN=teleop CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,digitalSignature,keyCertSign,cRLSign"
  echo "made CA $ca"
fi

# Governance (no XML comments: the plugin's parser rejects them): only participants with an
# identity signed by the CA take part; discovery and liveliness are encrypted, so an outsider
# learns neither topics nor partitions; payloads are encrypted (AES-GCM) and submessages
# authenticated, so samples can be neither read nor forged without the session keys.
if [[ ! -f "$dir/governance.p7s" ]]; then
  cat > "$dir/governance.xml" <<GOV
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="https://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
GOV
  sign "$dir/governance.xml" "$dir/governance.p7s"
fi

xml_list() {  # "a b" TAG -> <TAG>a</TAG><TAG>b</TAG>
  local out="" t
  for t in $1; do out+="<$2>$t</$2>"; done
  printf '%s' "$out"
}
# Validity in permissions: UTC, CCYY-MM-DDThh:mm:ss; start a day back for clock skew.
not_before=$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)
topic_xml=$(xml_list "$topics" topic)
part_xml=$(xml_list "$partitions" partition)

for n in "${names[@]}"; do
  d="$dir/$n"
  if [[ -f "$d/permissions.p7s" && -f "$d/cert.pem" && -f "$d/key.pem" ]]; then
    echo "kept $d"
    continue
  fi
  mkdir -p "$d"
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$d/key.pem" 2>/dev/null
  chmod 600 "$d/key.pem"
  openssl req -new -key "$d/key.pem" -out "$d/cert.csr" -subj "/O=$org/CN=$n"
  openssl x509 -req -in "$d/cert.csr" -CA "$ca" -CAkey "$ca_key" -CAcreateserial -CAserial "$dir/private/ca.srl" \
    -days "$days" -out "$d/cert.pem" 2>/dev/null
  rm -f "$d/cert.csr"
  # The grant's subject must equal the certificate's subject as the plugin prints it (RFC 2253,
  # no spaces after the commas): take it from the certificate itself.
  subject=$(openssl x509 -noout -subject -nameopt RFC2253 -in "$d/cert.pem" | sed 's/^subject=//')
  cat > "$d/permissions.xml" <<PERM
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="https://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="${n}_grant">
      <subject_name>$subject</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
        <publish>
          <topics>$topic_xml</topics>
          <partitions>$part_xml</partitions>
        </publish>
        <subscribe>
          <topics>$topic_xml</topics>
          <partitions>$part_xml</partitions>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
PERM
  sign "$d/permissions.xml" "$d/permissions.p7s"
  echo "made identity $d ($subject; topics: $topics; partitions: $partitions)"
done
