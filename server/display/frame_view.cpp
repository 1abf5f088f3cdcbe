#include "server/display/frame_view.h"

#include <stdexcept>
#include <string>

#include "server/display/gl.h"

namespace dtracer {
namespace {

// A full-viewport quad from gl_VertexID (no vertex buffer). Texture row 0 is
// the image's top row, so v runs downwards on screen.
constexpr const char* kQuadVertexShader = R"(#version 330 core
out vec2 uv;
void main() {
  vec2 corner = vec2(gl_VertexID & 1, gl_VertexID >> 1);
  uv = vec2(corner.x, 1.0 - corner.y);
  gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
)";

// Radiance -> display values, texel for texel (the target has the same size
// and row order as the radiance texture). Same mapping as display_value() in
// core/image/image_io.cpp, so the window shows what a PNG export holds.
constexpr const char* kMapFragmentShader = R"(#version 330 core
out vec4 color;
uniform sampler2D radiance;
uniform float range;
vec3 srgb(vec3 x) {
  return mix(1.055 * pow(x, vec3(1.0 / 2.4)) - 0.055, 12.92 * x, lessThanEqual(x, vec3(0.0031308)));
}
void main() {
  vec3 mapped = clamp(texelFetch(radiance, ivec2(gl_FragCoord.xy), 0).rgb / range, 0.0, 1.0);
  color = vec4(srgb(mapped), 1.0);
}
)";

constexpr const char* kShowFragmentShader = R"(#version 330 core
in vec2 uv;
out vec4 color;
uniform sampler2D display;
void main() { color = vec4(texture(display, uv).rgb, 1.0); }
)";

GLuint compile(GLenum kind, const char* source) {
  const GLuint shader = glCreateShader(kind);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096] = {};
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    glDeleteShader(shader);
    throw std::runtime_error(std::string("display shader: ") + log);
  }
  return shader;
}

GLuint link_program(const char* vertex_source, const char* fragment_source) {
  const GLuint vertex = compile(GL_VERTEX_SHADER, vertex_source);
  const GLuint fragment = compile(GL_FRAGMENT_SHADER, fragment_source);
  const GLuint program = glCreateProgram();
  glAttachShader(program, vertex);
  glAttachShader(program, fragment);
  glLinkProgram(program);
  glDeleteShader(vertex);
  glDeleteShader(fragment);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    glDeleteProgram(program);
    throw std::runtime_error("display shader: link failed");
  }
  return program;
}

GLuint make_texture(GLint internal_format, GLenum format, GLenum type, uint32_t width,
                    uint32_t height, GLint min_filter, const void* pixels) {
  GLuint texture = 0;
  glGenTextures(1, &texture);
  glBindTexture(GL_TEXTURE_2D, texture);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, min_filter);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexImage2D(GL_TEXTURE_2D, 0, internal_format, GLsizei(width), GLsizei(height), 0, format, type,
               pixels);
  return texture;
}

}  // namespace

FrameView::FrameView(uint32_t width, uint32_t height) : width_(width), height_(height) {
  map_program_ = link_program(kQuadVertexShader, kMapFragmentShader);
  show_program_ = link_program(kQuadVertexShader, kShowFragmentShader);
  range_location_ = glGetUniformLocation(map_program_, "range");
  glGenVertexArrays(1, &vertex_array_);  // core profile draws need one bound
  // Black until blocks arrive: a range change maps the whole texture.
  const std::vector<float> black(size_t{width} * height * 3, 0.0f);
  radiance_ = make_texture(GL_RGB32F, GL_RGB, GL_FLOAT, width, height, GL_NEAREST, black.data());
  // Shrinking (fit) filters linearly; at 1:1 and above pixels stay crisp and exact.
  display_ = make_texture(GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE, width, height, GL_LINEAR, nullptr);
  glGenFramebuffers(1, &framebuffer_);
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, display_, 0);
  const bool complete = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (!complete) throw std::runtime_error("display: the 8-bit framebuffer is incomplete");
  prime();
}

void FrameView::prime() {
  map_changes(1.0f);  // the whole image
  changed_.push_back(Block{0, 0, 0, 1, 1});
  map_changes(1.0f);  // one scissored block
  draw(PixelRect{0, 0, 1, 1}, PixelRect{0, 0, 1, 1}, 1, 1.0f);
  glFinish();
}

FrameView::~FrameView() {
  glDeleteFramebuffers(1, &framebuffer_);
  glDeleteTextures(1, &display_);
  glDeleteTextures(1, &radiance_);
  glDeleteVertexArrays(1, &vertex_array_);
  glDeleteProgram(show_program_);
  glDeleteProgram(map_program_);
}

void FrameView::upload(const Block& block, const float* rgb) {
  glBindTexture(GL_TEXTURE_2D, radiance_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  glTexSubImage2D(GL_TEXTURE_2D, 0, GLint(block.x), GLint(block.y), GLsizei(block.width),
                  GLsizei(block.height), GL_RGB, GL_FLOAT, rgb);
  changed_.push_back(block);
}

void FrameView::map_changes(float range) {
  const bool everything = range != mapped_range_;
  if (!everything && changed_.empty()) return;
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glViewport(0, 0, GLsizei(width_), GLsizei(height_));
  glUseProgram(map_program_);
  glUniform1f(range_location_, range);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, radiance_);
  glBindVertexArray(vertex_array_);
  if (everything) {
    glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
  } else {
    // Framebuffer rows are texture rows here (both count from row 0 of the
    // image), so a block's scissor is its own rectangle.
    glEnable(GL_SCISSOR_TEST);
    for (const Block& b : changed_) {
      glScissor(GLint(b.x), GLint(b.y), GLsizei(b.width), GLsizei(b.height));
      glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
    }
    glDisable(GL_SCISSOR_TEST);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  changed_.clear();
  mapped_range_ = range;
}

void FrameView::draw(const PixelRect& rect, const PixelRect& clip, int framebuffer_height,
                     float range) {
  glDisable(GL_BLEND);
  glDisable(GL_FRAMEBUFFER_SRGB);  // the values are already sRGB-encoded
  map_changes(range);
  if (rect.width <= 0 || rect.height <= 0) return;
  // The window's framebuffer counts rows from the bottom.
  glEnable(GL_SCISSOR_TEST);
  glScissor(clip.x, framebuffer_height - clip.y - clip.height, clip.width, clip.height);
  glViewport(rect.x, framebuffer_height - rect.y - rect.height, rect.width, rect.height);
  glUseProgram(show_program_);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, display_);
  glBindVertexArray(vertex_array_);
  glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
  glBindVertexArray(0);
  glUseProgram(0);
  glDisable(GL_SCISSOR_TEST);
}

}  // namespace dtracer
