// The desktop window: GLFW, an OpenGL 3.3 core context and Dear ImGui with
// its GLFW + OpenGL3 backends, set up and torn down in one place.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

struct GLFWwindow;

namespace dtracer {

// No display, or no OpenGL 3.3 core context on it: the caller can tell the
// user to run headless instead.
class DisplayUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Size2 {
  int width = 0, height = 0;
};

class DisplayWindow {
 public:
  // Throws DisplayUnavailable. The window is at most the monitor's work area.
  DisplayWindow(int width, int height, const std::string& title);
  ~DisplayWindow();
  DisplayWindow(const DisplayWindow&) = delete;
  DisplayWindow& operator=(const DisplayWindow&) = delete;

  GLFWwindow* handle() const { return window_; }
  bool should_close() const;
  void request_close();

  Size2 framebuffer_size() const;
  // Framebuffer pixels per window (ImGui) unit: 2 on a HiDPI screen.
  float pixel_ratio() const;

  // Sleeps until an input event, a wake() from another thread, or `seconds`.
  void wait_events(double seconds);
  // Thread-safe: makes wait_events return (the network thread calls it when
  // blocks arrive, so the UI does not poll).
  static void wake();

  void begin_imgui_frame();
  // Ends the ImGui frame and returns a hash of what it would draw: equal
  // hashes, same pixels, so an unchanged UI frame need not be redrawn.
  uint64_t finish_imgui_frame();
  void draw_imgui();  // renders the finished frame's draw lists
  void swap();

 private:
  GLFWwindow* window_ = nullptr;
};

}  // namespace dtracer
