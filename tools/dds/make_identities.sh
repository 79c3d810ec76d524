#!/bin/sh
# Creates the DDS Security material of a telemand split deployment (docs/link.md "Security"):
#   identity_ca.pem/.key       CA that signs the participants' identity certificates
#   permissions_ca.pem/.key    CA that signs governance and permissions documents
#   operator.pem/.key          identity "CN=telemand operator,O=telemand"
#   avatar.pem/.key            identity "CN=telemand avatar,O=telemand"
#   governance.xml/.p7s        authentication required, discovery/liveliness/data encrypted
#   permissions_operator.xml/.p7s  operator may publish only teleop_command (+ link_status)
#   permissions_avatar.xml/.p7s    avatar may publish only avatar_feedback (+ link_status)
# Copy to the operator station: identity_ca.pem permissions_ca.pem governance.p7s operator.pem
# operator.key permissions_operator.p7s; to the avatar the same with avatar.*. Keep the CA keys
# off both machines in production. Only openssl is needed.
#
# usage: tools/dds/make_identities.sh OUT_DIR [--days N] [--prefix rt/telemand] [--domains MIN-MAX]
set -eu

usage() { echo "usage: $0 OUT_DIR [--days N] [--prefix TOPIC_PREFIX] [--domains MIN-MAX]" >&2; exit 2; }
[ $# -ge 1 ] || usage
out=$1; shift
days=3650
prefix=rt/telemand
dmin=0; dmax=230
while [ $# -gt 0 ]; do
  case $1 in
    --days) days=$2; shift 2 ;;
    --prefix) prefix=$2; shift 2 ;;
    --domains) dmin=${2%-*}; dmax=${2#*-}; shift 2 ;;
    *) usage ;;
  esac
done
command -v openssl >/dev/null || { echo "$0: openssl not found (apt-get install openssl)" >&2; exit 1; }
mkdir -p "$out"
cd "$out"
umask 077

# EC P-256 keys: supported by Cyclone's auth plugin and cheap in the handshake.
newkey() { openssl ecparam -name prime256v1 -genkey -noout -out "$1" 2>/dev/null; }

# The permissions CA signs the S/MIME documents itself, so CA keys also carry digitalSignature.
ca() {  # ca NAME "CN"
  newkey "$1.key"
  openssl req -new -x509 -key "$1.key" -out "$1.pem" -days "$days" -sha256 -subj "/O=telemand/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature"
}

identity() {  # identity NAME "CN"
  newkey "$1.key"
  openssl req -new -key "$1.key" -out "$1.csr" -sha256 -subj "/O=telemand/CN=$2"
  printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA identity_ca.pem -CAkey identity_ca.key -CAcreateserial -out "$1.pem" \
    -days "$days" -sha256 -extfile "$1.ext" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}

sign() {  # sign FILE.xml -> FILE.p7s (S/MIME, signed by the permissions CA)
  openssl smime -sign -in "$1.xml" -text -out "$1.p7s" -signer permissions_ca.pem -inkey permissions_ca.key
}

ca identity_ca "telemand identity CA"
ca permissions_ca "telemand permissions CA"
identity operator "telemand operator"
identity avatar "telemand avatar"

not_before=$(date -u +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)

cat > governance.xml <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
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
          <topic_expression>$prefix/*</topic_expression>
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

permissions() {  # permissions NAME "CN" PUBLISHED SUBSCRIBED
  cat > "permissions_$1.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="telemand_$1">
      <subject_name>CN=$2,O=telemand</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
        <publish><topics><topic>$prefix/*/$3</topic><topic>$prefix/link_status</topic></topics></publish>
        <subscribe><topics><topic>$prefix/*/$4</topic><topic>$prefix/link_status</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  sign "permissions_$1"
}

sign governance
permissions operator "telemand operator" teleop_command avatar_feedback
permissions avatar "telemand avatar" avatar_feedback teleop_command
rm -f identity_ca.srl
chmod 644 ./*.pem ./*.xml ./*.p7s
echo "$0: wrote $(pwd): identity_ca.pem permissions_ca.pem governance.p7s operator.{pem,key} avatar.{pem,key} permissions_{operator,avatar}.p7s"
