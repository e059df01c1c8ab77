#!/usr/bin/env bash
# Makes a DDS Security keystore for the pursuit's nodes with openssl alone, in SROS2's layout
# (KEYSTORE/enclaves/<enclave>/ with identity_ca.cert.pem, cert.pem, key.pem,
# permissions_ca.cert.pem, governance.p7s, permissions.p7s), which ROS_SECURITY_KEYSTORE names:
#
#   - two CAs (prime256v1): the identity CA signs each enclave's certificate, the permissions
#     CA signs the governance and every permissions document (S/MIME, `openssl smime -sign
#     -text`);
#   - one identity per node process: /pursuit/world, /pursuit/organizer, /pursuit/pursuer_<i>,
#     /pursuit/evader_<j> (one process per node), /pursuit/pursuers and /pursuit/evaders
#     (--layout composed: one participant for all of them), /pursuit/all_in_one (the world's
#     process hosting every node), /pursuit/visualizer and /pursuit/recorder;
#   - the governance: no unauthenticated participant, join access control, discovery and
#     liveliness encrypted, every RTPS message encrypted (rtps_protection_kind ENCRYPT: with
#     the participants' keys, authenticated and confidential), read and write access control
#     on every topic. The endpoint-level protections (metadata_protection_kind,
#     data_protection_kind) are NONE: with them RustDDS 0.15.1 leaves endpoints unmatched or
#     samples undecoded (docs/UPSTREAM.md);
#   - per identity a permissions document allowing exactly the topics of its nodes: those the
#     topic table (msgs/src/topics.rs, its `publishers` and `subscribers`) gives their roles
#     (the recorder subscribes to every topic and /rosout), and what every ROS 2 node
#     has: /rosout, /parameter_events, ros_discovery_info and its own services (rq/<node>/*
#     read, rr/<node>/* written). Everything else is denied.
#
# Usage: launch_scripts/keystore.sh KEYSTORE [--pursuers N] [--evaders M]
#        launch_scripts/keystore.sh --rules [--pursuers N] [--evaders M]
#   KEYSTORE       a new or empty directory (made if missing)
#   --pursuers N   pursuer ids 0..N-1 (default 33, the paper's setup)
#   --evaders M    evader ids 0..M-1 (default 9)
#   --rules        print the permissions as `ENCLAVE publish|subscribe TOPIC` lines, make nothing
#   -h, --help     this text
#
# The private keys are unencrypted PKCS#8 (RustDDS reads no encrypted key; SROS2 writes them
# so too): keep the keystore's private/ directory and each key.pem to the run's user.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
TOPICS_RS="$REPO/msgs/src/topics.rs"

usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"; }
die() {
  printf 'keystore.sh: %s\n' "$*" >&2
  exit 2
}

KEYSTORE="" PURSUERS=33 EVADERS=9 RULES=0
while (($#)); do
  case "$1" in
  --pursuers | --evaders)
    (($# >= 2)) || die "$1 needs a value"
    [[ "$2" =~ ^[0-9]+$ ]] || die "$1 must be a whole number (got $2)"
    [[ "$1" == --pursuers ]] && PURSUERS="$2" || EVADERS="$2"
    shift 2
    ;;
  --rules) RULES=1 && shift ;;
  -h | --help) usage && exit 0 ;;
  -*) die "unknown option $1 (see --help)" ;;
  *)
    [[ -z "$KEYSTORE" ]] || die "one keystore directory only (got $KEYSTORE and $1)"
    KEYSTORE="$1" && shift
    ;;
  esac
done
((RULES)) || [[ -n "$KEYSTORE" ]] || die "no keystore directory given (see --help)"
[[ -f "$TOPICS_RS" ]] || die "no topic table at $TOPICS_RS"

# The topic table as `DDS-TOPIC<TAB>publishers<TAB>subscribers` lines, from every
# `pub const X: Topic = Topic { name: .., publishers: .., subscribers: .. }` of topics.rs.
# A topic name with `<k>` (one topic per group) becomes the glob `*`; ROS 2 topics are `rt/`.
table() {
  awk '
    /^pub const [A-Z_]+: Topic = Topic \{/ { inside = 1; name = pubs = subs = ""; next }
    inside && /^[[:space:]]*name:/        { name = $0; sub(/^[^"]*"/, "", name); sub(/".*$/, "", name) }
    inside && /^[[:space:]]*publishers:/  { pubs = $0; sub(/^[^"]*"/, "", pubs); sub(/".*$/, "", pubs) }
    inside && /^[[:space:]]*subscribers:/ { subs = $0; sub(/^[^"]*"/, "", subs); sub(/".*$/, "", subs) }
    inside && /^\};/ {
      inside = 0
      sub(/^\//, "", name); gsub(/<[a-z]+>/, "*", name)
      printf "rt/%s\t%s\t%s\n", name, pubs, subs
    }' "$TOPICS_RS"
}
TABLE="$(table)"
[[ "$(wc -l <<<"$TABLE")" -ge 10 ]] || die "cannot read the topic table from $TOPICS_RS"

# Whether a publishers/subscribers entry of the table names ROLE (world, organizer, pursuer,
# evader, visualizer); "nodes with use_sim_time" names every node.
names_role() {
  local entry="$1" role="$2"
  [[ "$entry" == *use_sim_time* && "$role" != recorder ]] && return 0
  case "$role" in
  pursuer | evader) [[ ",$entry," =~ [,\ ]${role}s[,\ ] ]] ;;
  *) [[ ",$entry," =~ [,\ ]${role}[,\ ] ]] ;;
  esac
}

# rules ENCLAVE "ROLES" "NODES": the lines `ENCLAVE publish|subscribe TOPIC`, sorted, unique.
rules() {
  local enclave="$1" roles="$2" nodes="$3" topic pubs subs role node
  {
    while IFS=$'\t' read -r topic pubs subs; do
      for role in $roles; do
        if [[ "$role" == recorder ]]; then
          printf '%s subscribe %s\n' "$enclave" "$topic" "$enclave" rt/rosout
          continue
        fi
        names_role "$pubs" "$role" && echo "$enclave publish $topic"
        names_role "$subs" "$role" && echo "$enclave subscribe $topic"
      done
    done <<<"$TABLE"
    for node in $nodes; do
      printf '%s publish %s\n' "$enclave" rt/rosout "$enclave" rt/parameter_events \
        "$enclave" ros_discovery_info "$enclave" "rr/$node/*"
      printf '%s subscribe %s\n' "$enclave" rt/parameter_events "$enclave" ros_discovery_info \
        "$enclave" "rq/$node/*"
    done
  } | sort -u
}

seq_names() { # seq_names PREFIX N: PREFIX_0 .. PREFIX_{N-1}
  local i
  for ((i = 0; i < $2; i++)); do printf '%s_%d ' "$1" "$i"; done
}
ALL_PURSUERS="$(seq_names pursuer "$PURSUERS")"
ALL_EVADERS="$(seq_names evader "$EVADERS")"

# Every identity: ENCLAVE|ROLES|NODES.
identities() {
  local n
  echo "/pursuit/world|world|world"
  echo "/pursuit/organizer|organizer|organizer"
  for n in $ALL_PURSUERS; do echo "/pursuit/$n|pursuer|$n"; done
  for n in $ALL_EVADERS; do echo "/pursuit/$n|evader|$n"; done
  echo "/pursuit/pursuers|pursuer|$ALL_PURSUERS"
  echo "/pursuit/evaders|evader|$ALL_EVADERS"
  echo "/pursuit/all_in_one|world organizer pursuer evader|world organizer $ALL_PURSUERS $ALL_EVADERS"
  echo "/pursuit/visualizer|visualizer|visualizer"
  echo "/pursuit/recorder|recorder|recorder"
}

if ((RULES)); then
  while IFS='|' read -r enclave roles nodes; do rules "$enclave" "$roles" "$nodes"; done < <(identities)
  exit 0
fi

command -v openssl >/dev/null || die "openssl is not installed"
mkdir -p "$KEYSTORE" || die "cannot create $KEYSTORE"
[[ -z "$(ls -A "$KEYSTORE")" ]] || die "$KEYSTORE is not empty; a keystore is made in a new directory"
KEYSTORE="$(cd "$KEYSTORE" && pwd)"
umask 077
mkdir -p "$KEYSTORE/public" "$KEYSTORE/private" "$KEYSTORE/enclaves"
LOG="$KEYSTORE/private/openssl.log"
ssl() { openssl "$@" >>"$LOG" 2>&1 || die "openssl $1 failed (see $LOG)"; }

# The CAs.
ssl ecparam -name prime256v1 -out "$KEYSTORE/private/ec_parameters.pem"
for ca in identity permissions; do
  ssl req -x509 -newkey "param:$KEYSTORE/private/ec_parameters.pem" -nodes \
    -keyout "$KEYSTORE/private/${ca}_ca.key.pem" -out "$KEYSTORE/public/${ca}_ca.cert.pem" \
    -days 3650 -subj "/O=Pursuit/CN=pursuit_${ca}_ca"
done
IDENTITY_CA="$KEYSTORE/public/identity_ca.cert.pem"
PERMISSIONS_CA="$KEYSTORE/public/permissions_ca.cert.pem"
sign() { # sign IN.xml OUT.p7s: S/MIME, signed by the permissions CA
  ssl smime -sign -in "$1" -text -out "$2" -signer "$PERMISSIONS_CA" \
    -inkey "$KEYSTORE/private/permissions_ca.key.pem"
}

# The governance, one for every enclave.
cat >"$KEYSTORE/enclaves/governance.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range>
          <min>0</min>
          <max>232</max>
        </id_range>
      </domains>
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
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$KEYSTORE/enclaves/governance.xml" "$KEYSTORE/enclaves/governance.p7s"

NOT_BEFORE="$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)"
NOT_AFTER="$(date -u -d '+3650 days' +%Y-%m-%dT%H:%M:%S)"
topics_xml() { # topics_xml ENCLAVE KIND: the <topic> elements of ENCLAVE's KIND rules
  local e k t
  while read -r e k t; do
    [[ "$e" == "$1" && "$k" == "$2" ]] && printf '              <topic>%s</topic>\n' "$t"
  done
}
serial=1
while IFS='|' read -r enclave roles nodes; do
  dir="$KEYSTORE/enclaves/${enclave#/}"
  cn="${enclave#/}"
  cn="${cn//\//.}"
  mkdir -p "$dir"
  ssl req -newkey "param:$KEYSTORE/private/ec_parameters.pem" -nodes -keyout "$dir/key.pem" \
    -out "$dir/cert.csr" -subj "/O=Pursuit/CN=$cn"
  serial=$((serial + 1))
  ssl x509 -req -days 3650 -in "$dir/cert.csr" -CA "$IDENTITY_CA" \
    -CAkey "$KEYSTORE/private/identity_ca.key.pem" -out "$dir/cert.pem" -set_serial "$serial"
  rm -f "$dir/cert.csr"
  RULES_OF="$(rules "$enclave" "$roles" "$nodes")"
  cat >"$dir/permissions.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$cn">
      <subject_name>CN=$cn,O=Pursuit</subject_name>
      <validity>
        <not_before>$NOT_BEFORE</not_before>
        <not_after>$NOT_AFTER</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range>
            <min>0</min>
            <max>232</max>
          </id_range>
        </domains>
        <publish>
          <topics>
$(topics_xml "$enclave" publish <<<"$RULES_OF")
          </topics>
        </publish>
        <subscribe>
          <topics>
$(topics_xml "$enclave" subscribe <<<"$RULES_OF")
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  sign "$dir/permissions.xml" "$dir/permissions.p7s"
  cp "$IDENTITY_CA" "$dir/identity_ca.cert.pem"
  cp "$PERMISSIONS_CA" "$dir/permissions_ca.cert.pem"
  cp "$KEYSTORE/enclaves/governance.p7s" "$dir/governance.p7s"
done < <(identities)
printf 'keystore.sh: %s: %d enclaves (%s pursuers, %s evaders)\n' "$KEYSTORE" \
  "$(identities | wc -l)" "$PURSUERS" "$EVADERS" >&2
