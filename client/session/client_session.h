// A compute client's side of the conversation without the socket: what it
// holds once HELLO is done (the scene being received, then the Scene and its
// Embree structures from INIT) and how a frame's ASSIGNs become its blocks.
// The socket client (client/net), the in-process frame helper of the tests,
// dtracer_accuracy and the protocol fuzzer all drive this code; the clock,
// the heartbeat and where messages go are injected.
//
// A frame is a FrameRun, made by RENDER: it holds the blocks its ASSIGNs
// named and not yet sent or cancelled. step() renders the next block (fixed
// spp) or round (adaptive or time-limited: pilot, then PILOT out and MINIMA
// in if the method needs the frame's minima, then rounds of unconverged
// pixels) and hands what it finished to the sink, with one DONE for every
// ASSIGN whose blocks are all sent or cancelled. Between steps the caller
// feeds in what arrived for the frame (ASSIGN, CANCEL, MINIMA) and decides
// whether the frame is still wanted; a run with nothing left waits for more.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "client/session/scene_store.h"
#include "core/protocol/protocol.h"
#include "core/protocol/scene_codec.h"
#include "core/render/adaptive_render.h"
#include "core/render/render.h"
#include "core/render/trace_scene.h"

namespace dtracer {

// Where a frame's results go, in the order the client sends them.
struct FrameSink {
  std::function<void(protocol::BlockResult)> block;         // 400 BLOCK
  std::function<void(const protocol::PilotResult&)> pilot;  // 402 PILOT (snr, contrast only)
  std::function<void(uint32_t frame)> done;                 // 401 DONE, one per ASSIGN
};
// A sink that turns each result into its protocol message.
FrameSink message_sink(std::function<void(protocol::Message)> send);

// What a frame asks of its surroundings while it renders; both may be empty.
struct FrameHooks {
  // Called between packets (a heartbeat: the caller decides whether to send ALIVE).
  std::function<void()> between_packets;
  // The seconds left of the job's time limit, counted from its RENDER (0 or
  // less once it has passed). Asked between packets and rounds, and only when
  // the job has a time limit.
  std::function<double()> seconds_left;
};

class FrameRun {
 public:
  FrameRun(FrameRun&&) = default;
  FrameRun(const FrameRun&) = delete;
  enum class Status {
    kWorking,         // step() again
    kAwaitingMinima,  // what is left waits for the frame's MINIMA
    kIdle,            // every block taken is sent or cancelled: waits for an ASSIGN
  };

  // Renders the next block, or the next round, and sends what it finished
  // (BLOCK, PILOT, DONE). Under a time limit, once it has passed, it sends
  // every block it holds with the samples it has.
  Status step();
  // What step() would do now, without doing it.
  Status status() const;
  // A message of this frame the run takes while it renders: ASSIGN, CANCEL, MINIMA.
  bool wants(const protocol::Message& m) const;
  // Takes a message wants() accepted; its values are validated (ProtocolError).
  void take(const protocol::Message& m);
  // ASSIGN's blocks, handed over in this process: each is rendered (and
  // sent) once, in the order given; 503 for one it already holds.
  void assign(const std::vector<uint32_t>& blocks);
  // CANCEL's: the blocks it still holds are dropped unsent; the others are
  // sent already and need nothing.
  void cancel(const std::vector<uint32_t>& blocks);
  // The frame's per-block minima (MINIMA's values), handed over in this process.
  void set_minima(std::vector<uint32_t> per_block);
  // In one thread: step() until idle, asking `minima` for the frame's
  // per-block minima whenever what is left awaits them (it must not be empty
  // if the method needs minima).
  void run_to_end(const std::function<std::vector<uint32_t>()>& minima = {});

  uint32_t frame() const { return job_.frame; }
  const BlockGrid& grid() const { return grid_; }
  // The blocks held: taken and neither sent nor cancelled.
  size_t held() const { return assignment_of_.size(); }
  // What was traced so far, the most rounds a block took and the stopping
  // tests made (adaptive).
  const TraceStats& stats() const;
  uint32_t rounds() const { return renderer_ ? renderer_->most_rounds() : 0; }
  uint64_t stop_checks() const { return renderer_ ? renderer_->stop_checks() : 0; }

 private:
  friend class ClientSession;
  FrameRun(const Scene& scene, const TraceScene& trace, const protocol::RenderJob& job,
           FrameSink sink, FrameHooks hooks);
  bool in_rounds() const { return renderer_.has_value(); }
  bool packet_check();
  bool out_of_time();
  double rays_left();
  void send_block(uint32_t block, BlockRadiance pixels);
  void release(uint32_t block);

  const Scene& scene_;
  const TraceScene& trace_;
  protocol::RenderJob job_;
  BlockGrid grid_;
  FrameSink sink_;
  FrameHooks hooks_;
  std::optional<AdaptiveRenderer> renderer_;  // adaptive or time-limited
  std::deque<uint32_t> fixed_blocks_;         // fixed: held, in the order taken
  TraceStats fixed_stats_;
  // Held block -> the ASSIGN it came with; per ASSIGN, its blocks still held.
  std::map<uint32_t, uint32_t> assignment_of_;
  std::vector<uint32_t> assignment_left_;
  bool fresh_ = false;  // blocks taken since the last round: they get theirs after the limit too
};

// A client between messages. Created empty (the scene arrives as messages)
// or from a scene in this process, as if its messages and INIT had come.
class ClientSession {
 public:
  // `store` holds the scenes this client has (it may outlive the session,
  // across reconnects); none: the session keeps one of its own, memory only.
  explicit ClientSession(const EmbreeDevice& device, DecodeLimits limits = {},
                         SceneStore* store = nullptr);
  ClientSession(const EmbreeDevice& device, Scene scene, const protocol::InitInfo& init);

  // SCENE: answered 404 HAVE if the store holds that id (then INIT takes the
  // scene from it), else OK, and the scene messages (200..209, 211) that
  // follow are taken in, each answered OK. INIT builds the scene and its
  // Embree structures (unless the store had them), checks that what arrived
  // has the announced id (502 if not), keeps it in the store, and is answered
  // OK. A new SCENE may follow INIT; its scene replaces the old one at its
  // INIT. MINIMA, ASSIGN or CANCEL that no run took, of a frame older than the
  // last RENDER (the camera moved on), is ignored: no answer; of any other
  // frame it is 503. A 5xx throws std::runtime_error with its text; anything
  // else, or bad contents, throws ProtocolError. RENDER and QUIT are the
  // caller's (start(), and leaving).
  std::optional<protocol::Message> handle(const protocol::Message& m);

  // A RENDER's frame, rendered at the RENDER's sizes (INIT's are the ones to
  // prepare for, docs/protocol.md); it holds no block until its first ASSIGN.
  // 503 before the first INIT. The session must outlive the run.
  FrameRun start(const protocol::RenderJob& job, FrameSink sink, FrameHooks hooks = {});

  bool has_scene() const { return ready_ != nullptr; }
  const Scene& scene() const { return ready_->scene; }
  const TraceScene& trace() const { return ready_->trace; }
  // The sizes of the last INIT.
  const protocol::InitInfo& init() const { return init_; }
  // Whether the last INIT's scene came from the store (nothing was shipped).
  bool scene_was_stored() const { return from_store_; }

 private:
  protocol::Message announce(const protocol::Message& m);
  void take_scene_message(const protocol::Message& m);
  void init(const protocol::Message& m);

  const EmbreeDevice& device_;
  DecodeLimits limits_;
  std::unique_ptr<SceneStore> own_store_;
  SceneStore& store_;
  std::optional<uint32_t> last_frame_;  // of the last RENDER
  SceneDecoder decoder_;
  // Between SCENE and INIT: the id announced, and either the store's scene
  // (built, or decoded from disk) or the messages arriving (and their bytes,
  // for the disk cache).
  std::optional<std::string> announced_;
  std::shared_ptr<const ReadyScene> stored_;
  std::optional<Scene> stored_unbuilt_;
  std::string recording_;
  bool recording_overflowed_ = false;
  std::shared_ptr<const ReadyScene> ready_;
  bool from_store_ = false;
  protocol::InitInfo init_;
};

}  // namespace dtracer
