#!/usr/bin/env bash
# Makes the DDS Security material for imavm_master and imavm_slave in DIR (Cyclone DDS's built-in
# plugins, OMG DDS Security 1.1): a certificate authority, an identity (key and certificate) for
# each of the two, the governance document (every topic encrypted and access-controlled, no
# unauthenticated participant) and the permissions (only the master may publish commands, only the
# slave feedback and state), both signed by the CA. Then run both executables with --security DIR.
# The CA's private key stays in DIR/ca_key.pem: keep it off the robots.
#
#   scripts/make_security.sh DIR [DAYS]      (default: 365 days of validity)
set -euo pipefail
[ $# -ge 1 ] || { sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
dir="$1"
days="${2:-365}"
command -v openssl >/dev/null || { echo "make_security: openssl is needed (apt-get install openssl)" >&2; exit 1; }
mkdir -p "$dir"
cd "$dir"
umask 077
ossl() { openssl "$@" 2>/dev/null; }

# the CA, and the two identities it signs (EC P-256)
ossl ecparam -name prime256v1 -genkey -noout -out ca_key.pem
ossl req -x509 -new -key ca_key.pem -days "$days" -subj "/CN=imavm CA" -out ca_cert.pem
for who in master slave; do
  ossl ecparam -name prime256v1 -genkey -noout -out "${who}_key.pem"
  ossl req -new -key "${who}_key.pem" -subj "/CN=imavm_${who}" -out "${who}.csr"
  ossl x509 -req -in "${who}.csr" -CA ca_cert.pem -CAkey ca_key.pem -CAcreateserial -days "$days" \
    -out "${who}_cert.pem"
  rm -f "${who}.csr"
done

not_before=$(date -u +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d "+${days} days" +%Y-%m-%dT%H:%M:%S)
domains='<domains><id_range><min>0</min><max>230</max></id_range></domains>'

cat > governance.xml <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      ${domains}
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML

grant() {  # NAME PUBLISHED... -- SUBSCRIBED...
  local name="$1"; shift
  local pub="" sub="" side=pub
  for t in "$@"; do
    if [ "$t" = "--" ]; then side=sub; continue; fi
    if [ $side = pub ]; then pub+="<topic>$t</topic>"; else sub+="<topic>$t</topic>"; fi
  done
  cat <<XML
    <grant name="${name}">
      <subject_name>CN=${name}</subject_name>
      <validity><not_before>${not_before}</not_before><not_after>${not_after}</not_after></validity>
      <allow_rule>
        ${domains}
        <publish><topics>${pub}</topics></publish>
        <subscribe><topics>${sub}</topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
XML
}
{
  cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
XML
  grant imavm_master imavm/operator_command imavm/heartbeat -- imavm/feedback imavm/formation_state imavm/heartbeat
  grant imavm_slave imavm/feedback imavm/formation_state imavm/heartbeat -- imavm/operator_command imavm/heartbeat
  cat <<XML
  </permissions>
</dds>
XML
} > permissions.xml

for doc in governance permissions; do
  ossl smime -sign -in "$doc.xml" -text -out "$doc.p7s" -signer ca_cert.pem -inkey ca_key.pem
done
chmod 0644 ca_cert.pem master_cert.pem slave_cert.pem governance.p7s permissions.p7s governance.xml permissions.xml
echo "make_security: $PWD: ca_cert.pem, {master,slave}_{cert,key}.pem, governance.p7s, permissions.p7s (valid $days days)"
