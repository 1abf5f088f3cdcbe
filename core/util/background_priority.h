// Threads that write finished frames (BMP, PNG, EXR) run at the lowest
// priority. A sequence's frame k is written while frame k + 1 renders, and
// that write begins at the very moment the next frame's RENDER must go out:
// on 2 cores, at normal priority it took the core the server's network
// thread or a local client was woken on, and they waited out its 3 ms
// (docs/performance.md, the Whitted animation). At nice 19 it still gets
// every idle moment, and one write at a time bounds how far it can lag.
#pragma once

#include <sys/resource.h>
#include <unistd.h>

namespace dtracer {

// Lowers the calling thread (not its process) to nice 19; best effort.
inline void lower_this_thread_to_background() {
  setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 19);
}

}  // namespace dtracer
