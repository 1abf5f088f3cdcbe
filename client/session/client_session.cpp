#include "client/session/client_session.h"

#include <stdexcept>
#include <string>
#include <utility>

namespace dtracer {

using protocol::Code;
using protocol::Message;

std::vector<uint32_t> rank_blocks(const BlockGrid& grid, uint32_t client_count, uint32_t rank) {
  std::vector<uint32_t> out;
  // In 64 bits: with N near 2^32, b + N would wrap around to a small block.
  for (uint64_t b = rank; b < grid.block_count(); b += client_count) {
    out.push_back(static_cast<uint32_t>(b));
  }
  return out;
}

FrameSink message_sink(std::function<void(const Message&)> send) {
  FrameSink sink;
  sink.block = [send](protocol::BlockResult result) { send(protocol::make_block(result)); };
  sink.pilot = [send](const protocol::PilotResult& pilot) { send(protocol::make_pilot(pilot)); };
  sink.done = [send](uint32_t frame) { send(protocol::make_done(frame)); };
  return sink;
}

// ---- FrameRun ----

FrameRun::FrameRun(const Scene& scene, const TraceScene& trace, const protocol::RenderJob& job,
                   FrameSink sink, FrameHooks hooks)
    : scene_(scene),
      trace_(trace),
      job_(job),
      grid_(block_grid(job.params)),
      sink_(std::move(sink)),
      hooks_(std::move(hooks)) {
  const RenderParams& p = job_.params;
  if (p.pilot != PilotMethod::kOff || p.time_limit > 0.0) renderer_.emplace(scene_, trace_, p);
  add_rank(job_.rank);
}

// The one loop over a rank's blocks; a lost client's rank joins a frame in
// rounds with the frame's own N.
void FrameRun::add_rank(uint32_t rank) {
  for (uint32_t b : rank_blocks(grid_, job_.client_count, rank)) {
    if (renderer_) {
      renderer_->add_block(b);
    } else {
      fixed_blocks_.push_back(b);
    }
  }
}

const TraceStats& FrameRun::stats() const {
  return renderer_ ? renderer_->stats() : fixed_stats_;
}

// Between packets: the heartbeat, then the time limit.
bool FrameRun::packet_check() {
  if (hooks_.between_packets) hooks_.between_packets();
  return job_.params.time_limit > 0.0 && hooks_.out_of_time && hooks_.out_of_time();
}

void FrameRun::send_block(uint32_t block, BlockRadiance pixels) {
  if (sink_.block)
    sink_.block({job_.frame, block, std::move(pixels.rgb), std::move(pixels.samples)});
}

FrameRun::Status FrameRun::step() {
  if (!in_rounds()) {
    // Fixed spp, no time limit: block after block, each sent as it finishes.
    if (next_fixed_ == fixed_blocks_.size()) return Status::kFinished;
    const uint32_t b = fixed_blocks_[next_fixed_++];
    send_block(b, render_block(scene_, trace_, grid_.block(b), job_.params, &fixed_stats_,
                               hooks_.between_packets));
    return Status::kWorking;
  }
  // Rounds over all the frame's blocks: pilot first, then (once the minima
  // are known, if the method needs them) every unconverged pixel.
  const AdaptiveRenderer::OutOfTime out_of_time = [this] { return packet_check(); };
  if (renderer_->finished() || out_of_time()) return Status::kFinished;
  const AdaptiveRenderer::RoundResult round = renderer_->run_round(out_of_time);
  ++rounds_;
  if (needs_block_minima(job_.params.pilot) && sink_.pilot) {
    for (const auto& [b, metric] : round.piloted) sink_.pilot({job_.frame, b, metric});
  }
  for (uint32_t b : round.completed) send_block(b, renderer_->result(b));
  return awaiting_minima() ? Status::kAwaitingMinima : Status::kWorking;
}

bool FrameRun::wants(const Message& m) const {
  if (!in_rounds()) return false;
  if (m.code == Code::kMinima) return !m.args.empty() && m.args[0] == std::to_string(job_.frame);
  return m.code == Code::kRender && protocol::parse_render(m).frame == job_.frame;
}

void FrameRun::take(const Message& m) {
  if (m.code == Code::kRender) {
    ++jobs_;
    add_rank(protocol::parse_render(m).rank);
  } else if (m.code == Code::kMinima) {
    set_minima(protocol::parse_minima(m, grid_, job_.params.spp).per_block);
  }
}

void FrameRun::set_minima(std::vector<uint32_t> per_block) {
  if (renderer_) renderer_->set_minima(std::move(per_block));
}

void FrameRun::finish() {
  if (renderer_) {
    for (uint32_t b : renderer_->unfinished_blocks()) send_block(b, renderer_->result(b));
  }
  if (sink_.done) {
    for (uint32_t i = 0; i < jobs_; ++i) sink_.done(job_.frame);
  }
}

void FrameRun::run_to_end(const std::function<std::vector<uint32_t>()>& minima) {
  while (true) {
    const Status status = step();
    if (status == Status::kFinished) break;
    if (status == Status::kAwaitingMinima) {  // only a renderer awaits minima
      if (!minima) throw std::logic_error("FrameRun::run_to_end: the frame needs its minima");
      set_minima(minima());
    }
  }
  finish();
}

// ---- ClientSession ----

ClientSession::ClientSession(const EmbreeDevice& device, DecodeLimits limits, SceneStore* store)
    : device_(device),
      limits_(limits),
      own_store_(store == nullptr ? std::make_unique<SceneStore>() : nullptr),
      store_(store == nullptr ? *own_store_ : *store),
      decoder_(limits) {}

ClientSession::ClientSession(const EmbreeDevice& device, Scene scene,
                             const protocol::InitInfo& init)
    : ClientSession(device) {
  ready_ = std::make_shared<const ReadyScene>(device_, std::move(scene));
  init_ = init;
}

std::optional<Message> ClientSession::handle(const Message& m) {
  switch (m.code) {
    case Code::kScene:
      return announce(m);
    case Code::kInit:
      init(m);
      return protocol::make_ok();
    case Code::kMinima:
      return std::nullopt;  // of a frame already finished or abandoned
    default:
      if (protocol::is_error(m.code)) {
        throw std::runtime_error("the server reported an error: " +
                                 std::string(protocol::free_text(m)));
      }
      take_scene_message(m);
      return protocol::make_ok();
  }
}

Message ClientSession::announce(const Message& m) {
  const std::string id = protocol::parse_scene(m);
  if (announced_)
    throw protocol::ProtocolError(Code::kBadSequence,
                                  "SCENE: another SCENE before the INIT of " + *announced_);
  announced_ = id;
  if ((stored_ = store_.in_memory(id))) return protocol::make_have(id);
  if ((stored_unbuilt_ = store_.from_disk(id, limits_))) return protocol::make_have(id);
  recording_.clear();
  recording_overflowed_ = false;
  return protocol::make_ok();
}

void ClientSession::take_scene_message(const Message& m) {
  if (is_scene_message(m.code)) {
    if (!announced_)
      throw protocol::ProtocolError(
          Code::kBadSequence, std::string(protocol::word(m.code)) + " before SCENE announced it");
    if (stored_ || stored_unbuilt_)
      throw protocol::ProtocolError(
          Code::kBadSequence,
          std::string(protocol::word(m.code)) + " after HAVE: this client has the scene");
  }
  decoder_.accept(m);  // refuses what is no scene message (503)
  if (!store_.records() || recording_overflowed_) return;
  recording_ += protocol::format(m);
  if (recording_.size() > store_.max_bytes()) {  // too large to keep: stop holding it
    recording_overflowed_ = true;
    store_.too_large(*announced_, recording_.size());
    recording_ = std::string();
  }
}

void ClientSession::init(const Message& m) {
  const protocol::InitInfo info = protocol::parse_init(m);
  if (!announced_) throw protocol::ProtocolError(Code::kBadSequence, "INIT before SCENE");
  const std::string id = *std::exchange(announced_, std::nullopt);
  from_store_ = stored_ || stored_unbuilt_;
  if (stored_) {
    ready_ = std::exchange(stored_, nullptr);
  } else if (stored_unbuilt_) {
    ready_ = std::make_shared<const ReadyScene>(device_, std::move(*stored_unbuilt_));
    stored_unbuilt_.reset();
  } else {
    DecodedScene decoded = decoder_.finish();  // which readies it for the next scene
    if (decoded.id != id)
      throw protocol::ProtocolError(
          Code::kBadPayload,
          "INIT: the scene received has id " + decoded.id + ", not " + id + " as SCENE announced");
    ready_ = std::make_shared<const ReadyScene>(device_, std::move(decoded.scene));
    if (!recording_overflowed_) store_.record(id, recording_);
    recording_ = std::string();
  }
  store_.keep(id, ready_);
  init_ = info;
}

FrameRun ClientSession::start(const protocol::RenderJob& job, FrameSink sink,
                              FrameHooks hooks) const {
  if (!ready_) {
    throw protocol::ProtocolError(Code::kBadSequence, "RENDER before the scene's INIT");
  }
  return FrameRun(ready_->scene, ready_->trace, job, std::move(sink), std::move(hooks));
}

}  // namespace dtracer
