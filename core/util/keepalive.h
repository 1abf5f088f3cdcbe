// TCP keepalive, the one setting both the server and the client put on their
// sockets: a host that vanishes (power cut, cable, a NAT that forgets the
// connection) sends no FIN or reset, and an idle peer owes nothing, so no
// timeout of ours would notice.
#pragma once

#include <string>

namespace dtracer {

// TCP keepalive: after `idle` seconds without traffic the kernel probes
// every `interval` seconds and gives up after `count` unanswered probes, so
// a peer whose host vanished is noticed even when nobody owes anything.
struct Keepalive {
  int idle = 10;
  int interval = 5;
  int count = 3;
};
// --keepalive SECONDS: probes after SECONDS idle, every SECONDS/2 (at least 1).
Keepalive keepalive_after(int seconds);
// Turns keepalive on with these timings; an empty string, or why not.
std::string configure_keepalive(int socket, const Keepalive& keepalive);

}  // namespace dtracer
