#!/usr/bin/env bash
# Starts the Fast DDS Discovery Server of a phevsim deployment over several hosts
# (docs/multi-host.md) in the foreground, after printing the environment the other
# hosts export.
#
#   deploy/multi-host/discovery_server.sh IP [PORT] [ID]
#
#   IP    the IPv4 address of this host that the workers and services reach (required:
#         no default, so that the server never listens on an interface by accident)
#   PORT  UDP port of the server (default 11811, Fast DDS' own)
#   ID    server id 0..255, its position in PHEVSIM_DISCOVERY_SERVER (default 0)
#
# The server is `fastdds discovery -i ID -l IP -p PORT` (Debian package fastdds-tools)
# with the profile discovery_server.xml beside this script (UDPv4 on IP only, lease 2 s).
# The binary `fastdds discovery` forwards to is exec'd directly: the Python wrapper
# runs it as a child that SIGTERM to the wrapper would leave behind.
# Stop it with Ctrl-C or SIGTERM.
set -euo pipefail

usage() { sed -n '6,11p' "$0" | sed 's/^# \{0,1\}//'; exit "$1"; }
[ $# -ge 1 ] && [ $# -le 3 ] || usage 2
case "$1" in -h|--help) usage 0 ;; esac

ip_address=$1
port=${2:-11811}
server_id=${3:-0}

if ! [[ $ip_address =~ ^([0-9]{1,3})\.([0-9]{1,3})\.([0-9]{1,3})\.([0-9]{1,3})$ ]] ||
   [ "${BASH_REMATCH[1]}" -gt 255 ] || [ "${BASH_REMATCH[2]}" -gt 255 ] ||
   [ "${BASH_REMATCH[3]}" -gt 255 ] || [ "${BASH_REMATCH[4]}" -gt 255 ] || [ "$ip_address" = 0.0.0.0 ]; then
  echo "discovery_server.sh: IP '$ip_address' is not an IPv4 address of a host (dotted, not 0.0.0.0)" >&2
  exit 2
fi
if ! [[ $port =~ ^[0-9]+$ ]] || [ "$port" -lt 1 ] || [ "$port" -gt 65535 ]; then
  echo "discovery_server.sh: PORT '$port' is not a UDP port (1..65535)" >&2
  exit 2
fi
if ! [[ $server_id =~ ^[0-9]+$ ]] || [ "$server_id" -gt 255 ]; then
  echo "discovery_server.sh: ID '$server_id' is not a server id (0..255)" >&2
  exit 2
fi
# The address must be this host's (of this network namespace): else the server would
# start and never be reached.
if command -v ip >/dev/null && ! ip -4 -o addr show | grep -q "inet $ip_address/"; then
  echo "discovery_server.sh: $ip_address is not an address of this host; its IPv4 addresses:" >&2
  ip -4 -o addr show | awk '{print "  " $4 " (" $2 ")"}' >&2
  exit 2
fi

server=$(command -v fast-discovery-server || true)
if [ -z "$server" ]; then
  if command -v fastdds >/dev/null; then
    server="fastdds discovery"
  else
    echo "discovery_server.sh: neither fast-discovery-server nor fastdds found: apt-get install fastdds-tools (deploy/install-deps.sh)" >&2
    exit 2
  fi
fi

# The entry of this server in PHEVSIM_DISCOVERY_SERVER: id i is the i-th entry.
entry=""
for ((i = 0; i < server_id; ++i)); do entry+=";"; done
entry+="$ip_address:$port"
cat <<INFO
phevsim discovery server $server_id on $ip_address:$port (UDP). On every other host:
  export PHEVSIM_DISCOVERY_SERVER='$entry'
  export PHEVSIM_DDS_INTERFACE=<that host's own IPv4 address on this network>
INFO

template="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/discovery_server.xml"
[ -r "$template" ] || { echo "discovery_server.sh: $template missing" >&2; exit 2; }
# The profile with this server's address, held open on file descriptor 3 and deleted
# at once: nothing is left behind, however the server ends (Fast DDS' XML parser
# needs a seekable file, not a pipe or a here-document).
profile=$(mktemp "${TMPDIR:-/tmp}/phevsim-discovery-server-XXXXXX")
sed "s/SERVER_IP/$ip_address/g" "$template" > "$profile"
exec 3<"$profile"
rm -f "$profile"
# shellcheck disable=SC2086  # "fastdds discovery" is two words
exec $server -i "$server_id" -l "$ip_address" -p "$port" -x /dev/fd/3
