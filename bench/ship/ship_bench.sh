#!/usr/bin/env bash
# Time until every client is ready for a scene (has answered INIT), for N
# stub clients (bench/ship/stub_clients.cpp: the protocol without decoding
# or a BVH) behind one link from the server: unlimited, or capped with a
# token bucket (tc tbf). The server and the clients live in two network
# namespaces joined by a veth pair; the cap is on the server's side, so all
# N clients share it like a farm behind one uplink. Everything it creates it
# removes, also when interrupted. Needs root (ip netns, tc).
#
#   bench/ship/ship_bench.sh BEFORE_BUILD AFTER_BUILD [SCENE.3ds ...]
#
# BEFORE_BUILD speaks protocol version 1, AFTER_BUILD version 3, whose scene
# shipping is version 2's (VERSIONS overrides, e.g. VERSIONS="3 3"). Without scenes: the shared data's Sponza
# and a 1M-triangle scene made from it (bench/ship/make_big_scene.py).
# CLIENTS (default "1 4 16 64"), RATES (default "unlimited 1gbit 100mbit")
# and TIMEOUT (seconds per run, default 60) may be set. Prints one line per
# run and a Markdown table at the end; the stub clients come from
# AFTER_BUILD.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
[ $# -ge 2 ] || { sed -n '2,19p' "$0" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || { echo "$0: needs root (ip netns, tc)" >&2; exit 2; }
before=$(cd "$1" && pwd) after=$(cd "$2" && pwd)
shift 2
read -r -a versions <<<"${VERSIONS:-1 3}"
read -r -a clients <<<"${CLIENTS:-1 4 16 64}"
read -r -a rates <<<"${RATES:-unlimited 1gbit 100mbit}"
timeout=${TIMEOUT:-60}
stubs=$after/dtracer_stub_clients
work=$(mktemp -d)
ns_server=dtship-server-$$ ns_clients=dtship-clients-$$
server_pid=""

cleanup() {
  if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; fi
  ip netns del "$ns_server" 2>/dev/null || true
  ip netns del "$ns_clients" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT INT TERM

scenes=("$@")
if [ ${#scenes[@]} -eq 0 ]; then
  sponza=${SHARED:-$root/../shared}/real3ds/sponza-dabrovic/sponza.3ds
  [ -f "$sponza" ] || { echo "$0: no scene given and $sponza is absent" >&2; exit 2; }
  scenes=("$sponza" "$(python3 "$root/bench/ship/make_big_scene.py" "$work/big" --model "$sponza")")
fi

ip netns add "$ns_server"
ip netns add "$ns_clients"
ip link add dtship-s$$ type veth peer name dtship-c$$
ip link set dtship-s$$ netns "$ns_server"
ip link set dtship-c$$ netns "$ns_clients"
ip -n "$ns_server" addr add 10.77.0.1/24 dev dtship-s$$
ip -n "$ns_clients" addr add 10.77.0.2/24 dev dtship-c$$
for ns in "$ns_server" "$ns_clients"; do ip -n "$ns" link set lo up; done
ip -n "$ns_server" link set dtship-s$$ up
ip -n "$ns_clients" link set dtship-c$$ up

set_rate() {
  ip netns exec "$ns_server" tc qdisc del dev dtship-s$$ root 2>/dev/null || true
  [ "$1" = unlimited ] && return
  ip netns exec "$ns_server" tc qdisc add dev dtship-s$$ root tbf rate "$1" burst 256kb latency 50ms
}

results=$work/results.tsv
: >"$results"
port=7300
builds=("$before" "$after")
labels=(before after)
for scene in "${scenes[@]}"; do
  for b in 0 1; do
    port=$((port + 1))
    log=$work/server-${labels[$b]}.log
    ip netns exec "$ns_server" "${builds[$b]}/dtracer_server" "$port" "$scene" 64 48 --headless \
      --clients 100000 --listen 10.77.0.1 -o "$work/unused.png" >"$log" 2>&1 &
    server_pid=$!
    for _ in $(seq 600); do grep -q "listening on" "$log" && break; sleep 0.5; done
    grep -q "listening on" "$log" || { echo "$0: the server did not start:" >&2; cat "$log" >&2; exit 1; }
    for rate in "${rates[@]}"; do
      set_rate "$rate"
      for n in "${clients[@]}"; do
        line=$(ip netns exec "$ns_clients" "$stubs" 10.77.0.1 "$port" "$n" \
          --version "${versions[$b]}" --timeout "$timeout" 2>/dev/null || true)
        # "ready K/N first F median M last L received B"
        read -r _ ready _ _ _ _ _ last _ bytes <<<"$line"
        if [ "$ready" = "$n/$n" ]; then value=$last; else value=">$timeout ($ready)"; fi
        per_client=$((bytes / n))
        printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$(basename "$scene")" "${labels[$b]}" "$rate" "$n" \
          "$value" "$per_client" | tee -a "$results"
        sleep 1
      done
    done
    kill "$server_pid"
    wait "$server_pid" 2>/dev/null || true
    server_pid=""
  done
done

echo
echo "| scene | build | link | $(printf '%s clients | ' "${clients[@]}")bytes per client |"
echo "| --- | --- | --- | $(printf -- '--- | %.0s' "${clients[@]}")--- |"
for scene in "${scenes[@]}"; do
  for label in "${labels[@]}"; do
    for rate in "${rates[@]}"; do
      row=$(awk -F'\t' -v s="$(basename "$scene")" -v b="$label" -v r="$rate" \
        '$1 == s && $2 == b && $3 == r { printf "%s s | ", $5; if ($6 > bytes) bytes = $6 } END { printf "%s", bytes }' \
        "$results")
      echo "| $(basename "$scene") | $label | $rate | $row |"
    done
  done
done
