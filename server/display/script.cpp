#include "server/display/script.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "core/util/error.h"
#include "server/display/settings.h"

namespace dtracer {
namespace {

// Argument kinds, one letter each: f = number, s = word. Optional ones follow
// a '|'.
const std::map<std::string, std::string>& command_table() {
  static const std::map<std::string, std::string> table = {
      {"wait", "|f"},  {"sleep", "f"},     {"orbit", "ff"},    {"look", "ff"},
      {"move", "fff"}, {"pan", "ff"},      {"dolly", "f"},     {"fov", "f"},
      {"reset", ""},   {"set", "ss"},      {"export", "s"},    {"screenshot", "s"},
      {"point", "f"},  {"save_path", "s"}, {"load_path", "s"}, {"mode", "s"},
      {"fps", "f"},    {"render_to", "s"}, {"play", ""},       {"stop", ""},
      {"quit", ""}};
  return table;
}

bool is_number(const std::string& word) {
  double value = 0;
  const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), value);
  return error == std::errc() && end == word.data() + word.size() && std::isfinite(value);
}

void check_arguments(const ScriptCommand& command, const std::string& kinds) {
  const size_t bar = kinds.find('|');
  const std::string required = kinds.substr(0, bar);
  const std::string all = bar == std::string::npos ? kinds : required + kinds.substr(bar + 1);
  if (command.args.size() < required.size() || command.args.size() > all.size()) {
    throw InputError(command.where + ": " + command.name + " takes " +
                     (required.size() == all.size()
                          ? std::to_string(all.size())
                          : std::to_string(required.size()) + " to " + std::to_string(all.size())) +
                     " argument(s), not " + std::to_string(command.args.size()));
  }
  for (size_t i = 0; i < command.args.size(); ++i) {
    if (all[i] == 'f' && !is_number(command.args[i])) {
      throw InputError(command.where + ": " + command.name + ": '" + command.args[i] +
                       "' is not a number");
    }
  }
}

// Values that only the command itself knows how to read.
void check_values(const ScriptCommand& command) {
  try {
    if (command.name == "set") {
      DisplaySettings scratch;
      apply_setting(scratch, command.args[0], command.args[1]);
    }
  } catch (const InputError& error) {
    throw InputError(command.where + ": set " + error.what());
  }
  if (command.name == "mode" && command.args[0] != "frames" && command.args[0] != "animation" &&
      command.args[0] != "realtime") {
    throw InputError(command.where + ": mode: '" + command.args[0] +
                     "' is not frames, animation or realtime");
  }
}

std::vector<std::string> words_of(const std::string& line) {
  std::istringstream in(line.substr(0, line.find('#')));
  std::vector<std::string> words;
  for (std::string word; in >> word;) words.push_back(word);
  return words;
}

}  // namespace

std::vector<ScriptCommand> load_gui_script(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot be read");
  std::vector<ScriptCommand> commands;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    std::vector<std::string> words = words_of(line);
    if (words.empty()) continue;
    ScriptCommand command;
    command.where = path.string() + ":" + std::to_string(number);
    command.name = words.front();
    command.args.assign(words.begin() + 1, words.end());
    const auto known = command_table().find(command.name);
    if (known == command_table().end()) {
      throw InputError(command.where + ": unknown command '" + command.name + "'");
    }
    check_arguments(command, known->second);
    check_values(command);
    commands.push_back(std::move(command));
  }
  return commands;
}

bool ScriptRunner::waiting(const ScriptHost& host, const ScriptCommand& command, double now) {
  if (command.name != "wait" && command.name != "sleep") return false;
  if (wait_started_ < 0) wait_started_ = now;
  const double elapsed = now - wait_started_;
  if (command.name == "sleep") return elapsed < std::stod(command.args[0]);
  if (host.settled()) return false;
  const double timeout = command.args.empty() ? 120.0 : std::stod(command.args[0]);
  if (elapsed > timeout) {
    throw InputError(command.where + ": wait: the frame was not complete after " +
                     std::to_string(timeout) + " s");
  }
  return true;
}

void ScriptRunner::step(ScriptHost& host, double now) {
  while (!finished()) {
    const ScriptCommand& command = commands_[next_];
    if (waiting(host, command, now)) return;
    wait_started_ = -1.0;
    ++next_;
    if (command.name == "wait" || command.name == "sleep") continue;
    try {
      host.run(command);
    } catch (const std::exception& error) {
      throw InputError(command.where + ": " + command.name + ": " + error.what());
    }
  }
}

}  // namespace dtracer
