#include "client/session/client_session.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace dtracer {

using protocol::Code;
using protocol::Message;

FrameSink message_sink(std::function<void(Message)> send) {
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
  if (!every_pixel_takes_spp(p)) renderer_.emplace(scene_, trace_, p);
}

void FrameRun::assign(const std::vector<uint32_t>& blocks) {
  std::vector<uint32_t> sorted = blocks;
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 0; i < sorted.size(); ++i) {
    const uint32_t b = sorted[i];
    const bool twice = assignment_of_.count(b) > 0 || (i > 0 && sorted[i - 1] == b);
    if (b >= grid_.block_count() || twice) {
      throw protocol::ProtocolError(
          Code::kBadSequence, "ASSIGN: block " + std::to_string(b) + " of frame " +
                                  std::to_string(job_.frame) +
                                  (twice ? " is this client's already" : " is not in the frame"));
    }
  }
  if (blocks.empty()) return;
  const auto assignment = static_cast<uint32_t>(assignment_left_.size());
  assignment_left_.push_back(static_cast<uint32_t>(blocks.size()));
  for (uint32_t b : blocks) {
    assignment_of_[b] = assignment;
    if (renderer_) {
      renderer_->add_block(b);
    } else {
      fixed_blocks_.push_back(b);
    }
  }
  fresh_ = true;
}

void FrameRun::cancel(const std::vector<uint32_t>& blocks) {
  for (uint32_t b : blocks) {
    if (assignment_of_.count(b) == 0) continue;  // sent already: the CANCEL crossed it
    if (renderer_) {
      renderer_->remove_block(b);
    } else {
      std::erase(fixed_blocks_, b);
    }
    release(b);
  }
}

// A block sent or cancelled: the last of its ASSIGN answers that ASSIGN with DONE.
void FrameRun::release(uint32_t block) {
  const auto held = assignment_of_.find(block);
  const uint32_t assignment = held->second;
  assignment_of_.erase(held);
  if (--assignment_left_[assignment] == 0 && sink_.done) sink_.done(job_.frame);
}

const TraceStats& FrameRun::stats() const {
  return renderer_ ? renderer_->stats() : fixed_stats_;
}

// Between packets: the heartbeat, then the time limit.
bool FrameRun::packet_check() {
  if (hooks_.between_packets) hooks_.between_packets();
  return out_of_time();
}

bool FrameRun::out_of_time() {
  return job_.params.time_limit > 0.0 && hooks_.seconds_left && hooks_.seconds_left() <= 0.0;
}

// The rays the time left allows at the rate since RENDER (waits for blocks
// or minima included, so it errs short); 0 while nothing is traced.
double FrameRun::rays_left() {
  if (job_.params.time_limit <= 0.0 || !hooks_.seconds_left) return 0.0;
  const double left = hooks_.seconds_left();
  const double elapsed = job_.params.time_limit - left;
  const TraceStats& traced = stats();
  const double rays = double(traced.rays + traced.shadow_rays);
  return left > 0.0 && elapsed > 0.0 ? rays / elapsed * left : 0.0;
}

void FrameRun::send_block(uint32_t block, BlockRadiance pixels) {
  if (renderer_) renderer_->remove_block(block);
  if (sink_.block)
    sink_.block({job_.frame, block, std::move(pixels.rgb), std::move(pixels.samples),
                 std::move(pixels.variance)});
  release(block);
}

FrameRun::Status FrameRun::status() const {
  if (assignment_of_.empty()) return Status::kIdle;
  if (in_rounds() && !renderer_->has_minima() && renderer_->all_piloted()) {
    return Status::kAwaitingMinima;
  }
  return Status::kWorking;
}

FrameRun::Status FrameRun::step() {
  if (assignment_of_.empty()) return Status::kIdle;
  if (!in_rounds()) {
    // Fixed spp, no time limit: block after block, each sent as it finishes.
    const uint32_t b = fixed_blocks_.front();
    fixed_blocks_.pop_front();
    send_block(b, render_block(scene_, trace_, grid_.block(b), job_.params, &fixed_stats_,
                               hooks_.between_packets));
    return status();
  }
  // Past the time limit, once every block has had its first round: every
  // block goes as it is, with the samples it has.
  if (!fresh_ && out_of_time()) {
    for (uint32_t b : renderer_->unfinished_blocks()) send_block(b, renderer_->result(b));
    return Status::kIdle;
  }
  if (status() == Status::kAwaitingMinima) return Status::kAwaitingMinima;
  // Rounds: pilot first, then (once the minima are known, if the method
  // needs them) the unconverged pixels.
  fresh_ = false;
  const AdaptiveRenderer::RoundResult round =
      renderer_->run_round([this] { return packet_check(); }, rays_left());
  if (needs_block_minima(job_.params.pilot) && sink_.pilot) {
    for (const auto& [b, metric] : round.piloted) sink_.pilot({job_.frame, b, metric});
  }
  for (uint32_t b : round.completed) send_block(b, renderer_->result(b));
  return status();
}

bool FrameRun::wants(const Message& m) const {
  if (m.code != Code::kMinima && m.code != Code::kAssign && m.code != Code::kCancel) return false;
  return !m.args.empty() && m.args[0] == std::to_string(job_.frame);
}

void FrameRun::take(const Message& m) {
  switch (m.code) {
    case Code::kAssign:
      return assign(protocol::parse_assign(m, grid_).blocks);
    case Code::kCancel:
      return cancel(protocol::parse_cancel(m, grid_).blocks);
    case Code::kMinima:
      return set_minima(protocol::parse_minima(m, grid_, job_.params.spp).per_block);
    default:
      throw std::logic_error("FrameRun::take: not a message of the frame");
  }
}

void FrameRun::set_minima(std::vector<uint32_t> per_block) {
  if (renderer_) renderer_->set_minima(std::move(per_block));
}

void FrameRun::run_to_end(const std::function<std::vector<uint32_t>()>& minima) {
  while (true) {
    const Status status = step();
    if (status == Status::kIdle) return;
    if (status == Status::kAwaitingMinima) {
      if (!minima) throw std::logic_error("FrameRun::run_to_end: the frame needs its minima");
      set_minima(minima());
    }
  }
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
    case Code::kAssign:
    case Code::kCancel: {
      // Of a frame the camera has left since: moot. Of any other, no run took it.
      const uint32_t frame = protocol::frame_number(m);
      if (last_frame_ && frame < *last_frame_) return std::nullopt;
      throw protocol::ProtocolError(Code::kBadSequence, std::string(protocol::word(m.code)) +
                                                            " for frame " + std::to_string(frame) +
                                                            ", which has no RENDER here");
    }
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

FrameRun ClientSession::start(const protocol::RenderJob& job, FrameSink sink, FrameHooks hooks) {
  if (!ready_) {
    throw protocol::ProtocolError(Code::kBadSequence, "RENDER before the scene's INIT");
  }
  last_frame_ = std::max(last_frame_.value_or(0), job.frame);
  return FrameRun(ready_->scene, ready_->trace, job, std::move(sink), std::move(hooks));
}

}  // namespace dtracer
