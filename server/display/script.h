// GUI scripts (--gui-script FILE): timed actions for tests, demos and
// screenshots, one command per line, run in order on the UI thread.
//   # comment
//   wait [TIMEOUT_S]        until the frame is refined and complete (default 120 s)
//   sleep SECONDS
//   orbit YAW PITCH         degrees, eye around the target
//   look YAW PITCH          degrees, view around the eye
//   move RIGHT UP FORWARD   scene sizes
//   pan RIGHT UP            scene sizes, in the image plane
//   dolly FACTOR            distance to target *= FACTOR
//   fov DEGREES | reset
//   set NAME VALUE          see apply_setting() in server/display/settings.h
//   export FILE             the current frame through write_image (.png .bmp .exr)
//   screenshot FILE         the whole window, GUI included, as PNG
//   point TIME | save_path FILE | load_path FILE
//   mode frames|animation|realtime | fps N | render_to PATTERN|off | play | stop
//   quit
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace dtracer {

struct ScriptCommand {
  std::string where;  // "file:line", for messages
  std::string name;
  std::vector<std::string> args;
};

// Checks every command, its argument count and its numbers (and `set`
// names and values) before anything runs. Throws InputError("file:line: ...").
std::vector<ScriptCommand> load_gui_script(const std::filesystem::path& path);

// What the runner drives: the display application.
class ScriptHost {
 public:
  virtual ~ScriptHost() = default;
  // The camera and settings are what the last frame was started with, that
  // frame is refined and complete, and no animation plays. Must turn false as
  // soon as run() has changed the camera or a setting, so that a following
  // `wait` waits for the new frame.
  virtual bool settled() const = 0;
  // Does one command other than wait and sleep; may throw.
  virtual void run(const ScriptCommand& command) = 0;
};

class ScriptRunner {
 public:
  ScriptRunner() = default;
  explicit ScriptRunner(std::vector<ScriptCommand> commands) : commands_(std::move(commands)) {}

  bool finished() const { return next_ >= commands_.size(); }
  // At a `wait`: the script watches the frame render, as a user would.
  bool waiting_for_frame() const { return !finished() && commands_[next_].name == "wait"; }
  // Runs commands until one must wait (for the frame or the clock) or the
  // script ends. Errors come back as InputError("file:line: name: problem").
  void step(ScriptHost& host, double now);

 private:
  bool waiting(const ScriptHost& host, const ScriptCommand& command, double now);

  std::vector<ScriptCommand> commands_;
  size_t next_ = 0;
  double wait_started_ = -1.0;  // < 0: the current command has not started waiting
};

}  // namespace dtracer
