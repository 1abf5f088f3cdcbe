# A LAN of network namespaces for trying the farm on one machine (root,
# iproute2), the topology tests/lan/lan.h builds for the suite: the server in
# a namespace of its own, each client node in its own, one veth pair per
# node (198.18.N.1 the server end, 198.18.N.2 the node end, N = node + 1;
# RFC 2544's benchmarking range, never routed). Sourced:
#
#   . bench/farm/lan.sh
#   lan_executables my.sh build      # $server_exe, $client_exe, checked; and root
#   lan_up 3                         # namespaces $LAN-s, $LAN-n0 .. $LAN-n2
#   lan_cap 2 1mbit                  # node 2's link, both directions (tc tbf)
#   lan_link 0 down                  # node 0's cable pulled (up: back)
#   ip netns exec "$LAN-s" build/dtracer_server ... --listen 0.0.0.0 --port 7000
#   ip netns exec "$LAN-n0" build/dtracer_client --retry "$(lan_server 0)" 7000
#   lan_down                         # kills what runs inside, removes it all
#
# Names are "dtlan-<pid>-...": the LAN tests remove those whose shell is gone.
LAN=dtlan-$$-sh

lan_server() { echo "198.18.$(($1 + 1)).1"; }

# The farm's executables of build directory $2 as $server_exe and
# $client_exe, checked, and root checked; errors name the script $1.
lan_executables() {
  local script=$1 exe
  server_exe=$(realpath "$2/dtracer_server")
  client_exe=$(realpath "$2/dtracer_client")
  for exe in "$server_exe" "$client_exe"; do
    [[ -x "$exe" ]] || { echo "$script: no $exe (build it, or pass --build DIR)" >&2; exit 2; }
  done
  [[ $EUID -eq 0 ]] || { echo "$script: network namespaces need root" >&2; exit 2; }
}

# Waits until the server of pid $2, logging to $3, listens (it loads the
# scene first); if it dies first, prints its log and exits, naming script $1.
lan_wait_listening() {
  until grep -q "listening on" "$3"; do
    kill -0 "$2" 2>/dev/null || { echo "$1: the server failed:" >&2; cat "$3" >&2; exit 1; }
    sleep 0.05
  done
}

lan_up() {
  local nodes=$1 n ns
  ip netns add "$LAN-s"
  ip -n "$LAN-s" link set lo up
  for ((n = 0; n < nodes; n++)); do
    ns=$LAN-n$n
    ip netns add "$ns"
    ip -n "$LAN-s" link add "n$n" type veth peer name eth0 netns "$ns"
    ip -n "$LAN-s" addr add "198.18.$((n + 1)).1/24" dev "n$n"
    ip -n "$ns" addr add "198.18.$((n + 1)).2/24" dev eth0
    ip -n "$LAN-s" link set "n$n" up
    ip -n "$ns" link set eth0 up
    ip -n "$ns" link set lo up
  done
}

# A queue of 100 ms at the rate plus a 16 KB burst, as Lan::cap.
lan_cap() {
  local tbf=(root tbf rate "$2" burst 16kb latency 100ms)
  tc -n "$LAN-s" qdisc replace dev "n$1" "${tbf[@]}"
  tc -n "$LAN-n$1" qdisc replace dev eth0 "${tbf[@]}"
}

lan_link() { ip -n "$LAN-n$1" link set eth0 "$2"; }

lan_down() {
  local ns pid
  for ns in $(ip netns list | awk '{print $1}' | grep "^$LAN-" || true); do
    for pid in $(ip netns pids "$ns"); do kill -9 "$pid" 2>/dev/null || true; done
    ip netns del "$ns"
  done
}
