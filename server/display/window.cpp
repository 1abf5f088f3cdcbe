#include "server/display/window.h"

#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <atomic>
#include <functional>
#include <iostream>
#include <string_view>

#include "server/display/gl.h"

namespace dtracer {
namespace {

// glfwPostEmptyEvent must not be called before glfwInit or after
// glfwTerminate; the network thread may call wake() at any time.
std::atomic<bool> glfw_alive{false};

void report_glfw_error(int code, const char* description) {
  std::cerr << "dtracer_server: GLFW error " << code << ": " << description << "\n";
}

void set_context_hints() {
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
}

// Shrinks the requested size to the monitor's work area (a window larger than
// the screen would hide the panel's bottom).
Size2 fit_to_monitor(int width, int height) {
  GLFWmonitor* monitor = glfwGetPrimaryMonitor();
  if (!monitor) return {width, height};
  int x = 0, y = 0, w = 0, h = 0;
  glfwGetMonitorWorkarea(monitor, &x, &y, &w, &h);
  if (w <= 0 || h <= 0) return {width, height};
  return {std::min(width, w), std::min(height, h)};
}

}  // namespace

DisplayWindow::DisplayWindow(int width, int height, const std::string& title) {
  glfwSetErrorCallback(report_glfw_error);
  if (!glfwInit()) throw DisplayUnavailable("no display (GLFW could not initialize)");
  glfw_alive = true;
  set_context_hints();
  const Size2 size = fit_to_monitor(width, height);
  window_ = glfwCreateWindow(size.width, size.height, title.c_str(), nullptr, nullptr);
  if (!window_) {
    glfw_alive = false;
    glfwTerminate();
    throw DisplayUnavailable("no OpenGL 3.3 core context on this display");
  }
  glfwMakeContextCurrent(window_);
  glfwSwapInterval(1);  // vsync where the driver has it; the app caps its rate anyway

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the user's directory
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window_, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
}

DisplayWindow::~DisplayWindow() {
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfw_alive = false;
  glfwDestroyWindow(window_);
  glfwTerminate();
}

bool DisplayWindow::should_close() const {
  return glfwWindowShouldClose(window_);
}
void DisplayWindow::request_close() {
  glfwSetWindowShouldClose(window_, GLFW_TRUE);
}

Size2 DisplayWindow::framebuffer_size() const {
  Size2 size;
  glfwGetFramebufferSize(window_, &size.width, &size.height);
  return size;
}

float DisplayWindow::pixel_ratio() const {
  int window_width = 0, window_height = 0;
  glfwGetWindowSize(window_, &window_width, &window_height);
  const Size2 fb = framebuffer_size();
  return window_width > 0 ? float(fb.width) / float(window_width) : 1.0f;
}

void DisplayWindow::wait_events(double seconds) {
  if (seconds > 0) {
    glfwWaitEventsTimeout(seconds);
  } else {
    glfwPollEvents();
  }
}

void DisplayWindow::wake() {
  if (glfw_alive) glfwPostEmptyEvent();
}

void DisplayWindow::begin_imgui_frame() {
  ImGui_ImplOpenGL3_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
}

uint64_t DisplayWindow::finish_imgui_frame() {
  ImGui::Render();
  const ImDrawData* data = ImGui::GetDrawData();
  uint64_t hash = 1469598103934665603ull;
  auto mix = [&hash](const void* bytes, size_t size) {
    const std::string_view view(static_cast<const char*>(bytes), size);
    hash = (hash ^ std::hash<std::string_view>{}(view)) * 1099511628211ull;
  };
  mix(&data->DisplaySize, sizeof data->DisplaySize);
  for (int i = 0; i < data->CmdListsCount; ++i) {
    const ImDrawList* list = data->CmdLists[i];
    mix(list->VtxBuffer.Data, size_t(list->VtxBuffer.Size) * sizeof(ImDrawVert));
    mix(list->IdxBuffer.Data, size_t(list->IdxBuffer.Size) * sizeof(ImDrawIdx));
    for (const ImDrawCmd& cmd : list->CmdBuffer) {
      mix(&cmd.ClipRect, sizeof cmd.ClipRect);
      mix(&cmd.ElemCount, sizeof cmd.ElemCount);
    }
  }
  return hash;
}

void DisplayWindow::draw_imgui() {
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

void DisplayWindow::swap() {
  glfwSwapBuffers(window_);
}

}  // namespace dtracer
