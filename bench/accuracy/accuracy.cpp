// dtracer_accuracy: measures the speed/accuracy trade of fixed and adaptive
// sampling (thesis ch. 6), in-process, with the farm's clients' own code:
//
//   dtracer_accuracy SCENE.3ds [CONFIG] (--reference REF.exr | --reference-spp N)
//                    [--size WxH] [--threads T] --out DIR [--study LIST] [options]
//
// Every frame is rendered by the client's session (client/session: block by
// block for fixed spp, --psm off; AdaptiveRenderer rounds for snr, contrast,
// halfbuffer, interval) with the RenderParams a server would send (path
// tracing, block 32x32, B = 5, one fixed seed). T threads play T clients,
// client i holding the blocks b with b mod T = i; for snr/contrast the
// threads meet once every block has its pilot, and the frame's minima
// (block_minima over all PILOT metrics, as the server computes them) are
// handed to every client, as MINIMA would be.
// Timing is the wall clock (and the process CPU time) of the render only.
//
// Error is the thesis' RMS (eq. 6.1) on linear radiance against the
// reference: an EXR, or --reference-passes fixed renders of --reference-spp
// samples in all, with other seeds (independent of every measured frame),
// cached in DIR. The cached reference also stores its own per-pixel variance
// of the mean (from the spread of the passes: a pixel's samples are a
// scrambled Sobol sequence, not independent), so the reference's noise can
// be taken out of the measured error:
// E|img - ref|^2 = E|img - truth|^2 + E|ref - truth|^2 for independent images.
//
// Studies (--study, comma-separated; default all):
//   fixed       RMSE vs spp for fixed sampling (Fig. 6.2); fits the log-log slope.
//   adaptive    RMSE vs average spp for each --methods x --max-spp x --ci x
//               --stop-range (Fig. 6.3), with the checks (pixels below their block's
//               minimum, blocks left at the pilot) and per-pixel maps.
//   equal-time  for each adaptive run of --max-spp in --equal-time-spp, a fixed
//               render whose spp matches the adaptive run's CPU time (interpolated
//               on the fixed study's curve, then rescaled once by the render's own
//               time if it missed by more than 5 %), the two timed --repeat times in
//               alternation, with its error maps: equal-time RMSE, 99.9th
//               percentile and max of the per-pixel error.
//   time-limit  frames of each --methods (and fixed sampling) cut at each of
//               --time-limits seconds, against fixed sampling run to its end at the
//               same CPU time on the fixed study's curve and a fixed frame of as
//               many rays (accuracy_time_limit.csv; not in the default). With
//               --ray-clock R each client's clock runs on its rays traced, R a
//               second: frames that no host's speed changes.
//   estimate    the frames' own error estimate against the measured RMSE, for
//               fixed --fixed-spp, each --methods x --max-spp and interval runs
//               to each --target-error (not in the default; accuracy_estimate.csv).
//   stop-cost   microseconds per call of the stopping tests (not in the default).
//   tables      renders nothing: rewrites accuracy_time.csv from DIR's CSVs.
// accuracy_time.csv (Fig. 6.5/6.6) is written whenever fixed and adaptive data
// are both in DIR: each adaptive run's RMSE against the fixed curve's at the
// same wall time and CPU time (a power law fitted to the fixed runs) and at
// the same average spp.
// Finally bench/accuracy/plot_accuracy.py DIR is run (--no-plot to skip).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <barrier>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "client/session/client_session.h"
#include "core/adaptive/adaptive.h"
#include "core/frame/frame_image.h"
#include "core/frame/render_params.h"
#include "core/image/image_io.h"
#include "core/loader/scene_loader.h"
#include "core/render/render.h"
#include "core/sampling/rng.h"
#include "core/util/atomic_file.h"
#include "core/util/cpu_features.h"
#include "core/util/size_text.h"

#ifndef DTRACER_SOURCE_DIR
#define DTRACER_SOURCE_DIR "."
#endif

namespace dtracer {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// ---------------------------------------------------------------- rendering

struct Loaded {
  EmbreeDevice device;
  std::unique_ptr<ClientSession> session;  // the scene as a client holds it
  const Scene& scene() const { return session->scene(); }
};

struct Frame {
  explicit Frame(uint32_t w, uint32_t h) : image(w, h) {}
  FrameImage image;
  double wall = 0.0, cpu = 0.0;  // seconds, render only
  uint64_t samples = 0;
  uint64_t rays = 0;                   // closest-hit and shadow rays traced
  uint32_t rounds = 0;                 // adaptive: the most rounds a block took
  uint64_t stop_checks = 0;            // adaptive: stopping tests on a pixel's statistics
  std::vector<uint32_t> minima;        // adaptive: per block
  std::vector<double> metrics;         // adaptive snr/contrast: per block pilot metric
  std::vector<float> variance;         // reference only: variance of the mean, 3 per pixel
};

uint64_t total_samples(const FrameImage& image) {
  return std::accumulate(image.samples().begin(), image.samples().end(), uint64_t{0});
}

// A frame as `threads` clients render it: each thread runs the client's
// session for its interleaved share; for snr/contrast the threads meet once
// every share awaits its minima, which come from all the PILOTs, as the
// server's MINIMA does. A time limit runs on the wall clock, or with
// `rays_per_second` > 0 on each client's rays traced (a frame the host's
// speed and load do not change).
Frame render_frame(const Loaded& s, const RenderParams& p, uint32_t threads,
                   double rays_per_second = 0.0) {
  const BlockGrid grid = block_grid(p);
  threads = std::clamp(threads, 1u, grid.block_count());
  Frame out(p.width, p.height);
  out.metrics.assign(grid.block_count(), std::nan(""));
  std::vector<uint32_t> minima;
  auto server = [&]() noexcept {
    minima = block_minima(out.metrics, p.spp);  // what MINIMA carries
  };
  std::barrier meet(static_cast<std::ptrdiff_t>(threads), server);
  std::vector<BlockRadiance> blocks(grid.block_count());
  FrameSink sink;  // each thread writes only its own blocks
  sink.block = [&](protocol::BlockResult r) {
    blocks[r.block] = {std::move(r.rgb), std::move(r.samples), std::move(r.variance)};
  };
  sink.pilot = [&](const protocol::PilotResult& pilot) { out.metrics[pilot.block] = pilot.metric; };
  std::vector<uint32_t> rounds(threads, 0);
  std::vector<uint64_t> rays(threads, 0);
  std::vector<uint64_t> checks(threads, 0);
  const double cpu0 = cpu_seconds();
  const auto start = Clock::now();
  std::vector<FrameRun> runs;  // made here: start() notes the frame in the session
  runs.reserve(threads);
  for (uint32_t rank = 0; rank < threads; ++rank) {
    FrameHooks hooks;  // a time limit counts from here, as a client's from its RENDER
    hooks.seconds_left = [&start, &runs, rank, rays_per_second, limit = p.time_limit] {
      if (rays_per_second > 0.0) {  // asked on the rank's own thread
        const TraceStats& traced = runs[rank].stats();
        return limit - double(traced.rays + traced.shadow_rays) / rays_per_second;
      }
      return limit - std::chrono::duration<double>(Clock::now() - start).count();
    };
    runs.push_back(s.session->start({0, p}, sink, hooks));
    runs.back().assign(grid.interleaved_share(threads, rank));
  }
  std::vector<std::thread> pool;
  for (uint32_t rank = 0; rank < threads; ++rank) {
    pool.emplace_back([&, rank] {
      FrameRun& run = runs[rank];
      bool met = false;
      run.run_to_end([&] {
        meet.arrive_and_wait();  // every rank's PILOTs are in; MINIMA comes back
        met = true;
        return minima;
      });
      if (!met) meet.arrive_and_drop();
      rounds[rank] = run.rounds();
      rays[rank] = run.stats().rays + run.stats().shadow_rays;
      checks[rank] = run.stop_checks();
    });
  }
  for (std::thread& t : pool) t.join();
  out.wall = std::chrono::duration<double>(Clock::now() - start).count();
  out.cpu = cpu_seconds() - cpu0;
  for (uint32_t b = 0; b < grid.block_count(); ++b) out.image.set_block(grid.block(b), blocks[b]);
  out.samples = total_samples(out.image);
  out.rays = std::accumulate(rays.begin(), rays.end(), uint64_t{0});
  if (p.pilot == PilotMethod::kOff) {
    out.metrics.clear();
    return out;
  }
  out.rounds = *std::max_element(rounds.begin(), rounds.end());
  out.stop_checks = std::accumulate(checks.begin(), checks.end(), uint64_t{0});
  out.minima = needs_block_minima(p.pilot)
                   ? minima
                   : std::vector<uint32_t>(grid.block_count(), pilot_samples(p.spp));
  if (!needs_block_minima(p.pilot)) out.metrics.clear();
  return out;
}

// Fixed spp, block after block.
Frame render_fixed(const Loaded& s, const RenderParams& p, uint32_t threads) {
  return render_frame(s, p, threads);
}

// The reference: `passes` independent fixed renders (seeds p.seed + k) of
// p.spp / passes samples each, averaged, with the variance of each pixel's
// mean from the spread of the pass means. A pixel's samples are one
// scrambled Sobol sequence, not independent draws, so the samples' own
// variance over n would overstate the error of their mean. No client renders
// this way (passes of other seeds, kept apart), so this is its own loop over
// each thread's share of blocks, not the session's.
Frame render_reference(const Loaded& s, const RenderParams& p, uint32_t passes, uint32_t threads) {
  const BlockGrid grid = block_grid(p);
  threads = std::clamp(threads, 1u, grid.block_count());
  Frame out(p.width, p.height);
  out.variance.assign(size_t{p.width} * p.height * 3, 0.0f);
  std::vector<BlockRadiance> blocks(grid.block_count());
  const uint32_t per_pass = p.spp / passes;
  const double cpu0 = cpu_seconds();
  const auto start = Clock::now();
  std::vector<std::thread> pool;
  for (uint32_t rank = 0; rank < threads; ++rank) {
    pool.emplace_back([&, rank] {
      for (uint32_t b : grid.interleaved_share(threads, rank)) {
        const Block block = grid.block(b);
        std::vector<PixelSamples> work(block.pixel_count());
        for (uint32_t i = 0; i < block.pixel_count(); ++i) work[i] = {i, 0, per_pass};
        // Per pixel, the sum and the sum of squares of the pass means.
        std::vector<glm::dvec3> sum(block.pixel_count(), glm::dvec3(0.0)), sq = sum;
        for (uint32_t k = 0; k < passes; ++k) {
          RenderParams pass = p;
          pass.seed = p.seed + k;
          pass.spp = per_pass;  // each pass is a frame of its own: its samples' order
          std::vector<glm::dvec3> pass_sum(block.pixel_count(), glm::dvec3(0.0));
          TraceStats stats;
          render_samples(s.scene(), s.session->trace(), block, pass, work, stats,
                         [&](const CameraPacket& packet, const PacketRadiance& radiance) {
                           for (int lane = 0; lane < packet.count; ++lane) {
                             pass_sum[packet.pixel[lane]] += glm::dvec3(radiance[lane]);
                           }
                         });
          for (uint32_t i = 0; i < block.pixel_count(); ++i) {
            const glm::dvec3 mean = pass_sum[i] / double(per_pass);
            sum[i] += mean;
            sq[i] += mean * mean;
          }
        }
        BlockRadiance& br = blocks[b];
        br.rgb.resize(size_t{block.pixel_count()} * 3);
        br.samples.assign(block.pixel_count(), per_pass * passes);
        const double k = passes;
        for (uint32_t i = 0; i < block.pixel_count(); ++i) {
          const uint32_t x = block.x + i % block.width, y = block.y + i / block.width;
          for (int c = 0; c < 3; ++c) {
            const double mean = sum[i][c] / k;
            br.rgb[3 * i + c] = static_cast<float>(mean);
            const double var = k > 1 ? std::max(0.0, (sq[i][c] - k * mean * mean) / (k - 1)) : 0.0;
            out.variance[(size_t{y} * p.width + x) * 3 + c] = static_cast<float>(var / k);
          }
        }
      }
    });
  }
  for (std::thread& t : pool) t.join();
  out.wall = std::chrono::duration<double>(Clock::now() - start).count();
  out.cpu = cpu_seconds() - cpu0;
  for (uint32_t b = 0; b < grid.block_count(); ++b) out.image.set_block(grid.block(b), blocks[b]);
  out.samples = total_samples(out.image);
  return out;
}

// Adaptive, without a time limit.
Frame render_adaptive(const Loaded& s, const RenderParams& p, uint32_t threads) {
  return render_frame(s, p, threads);
}

// ------------------------------------------------------------------- errors

struct Reference {
  FrameImage image{0, 0};
  std::vector<float> variance;  // of the mean, 3 per pixel; empty if unknown
  double noise_ms = 0.0;        // mean over pixels of the summed variance: E|ref - truth|^2
  std::string source;
};

struct ErrorStats {
  double rmse_raw = 0.0;  // sqrt(mean |img - ref|^2)
  double rmse = 0.0;      // the same with the reference's noise taken out
  double p999 = 0.0, max = 0.0, p99 = 0.0;  // of the per-pixel |img - ref|
  // Share of the squared error in pixels whose reference exceeds 1 in some
  // channel: what a display-value stop with range 1 sees clamped.
  double hot_share = 0.0;
  // What the display shows (range 1, sRGB, 8 bits): RMS over pixels of the
  // RGB difference in levels, and the 99.9th percentile of the largest
  // channel difference.
  double display_rmse = 0.0, display_p999 = 0.0;
  std::vector<float> per_pixel;
};

ErrorStats error_against(const FrameImage& image, const Reference& ref) {
  if (image.width() != ref.image.width() || image.height() != ref.image.height()) {
    throw std::runtime_error("the reference is " + std::to_string(ref.image.width()) + "x" +
                             std::to_string(ref.image.height()) + ", the render " +
                             std::to_string(image.width()) + "x" + std::to_string(image.height()));
  }
  ErrorStats e;
  const size_t n = size_t{image.width()} * image.height();
  e.per_pixel.resize(n);
  double sum = 0.0, hot = 0.0;
  for (size_t i = 0; i < n; ++i) {
    double d2 = 0.0;
    bool is_hot = false;
    for (int c = 0; c < 3; ++c) {
      const double d = double(image.rgb()[3 * i + c]) - double(ref.image.rgb()[3 * i + c]);
      d2 += d * d;
      is_hot = is_hot || ref.image.rgb()[3 * i + c] > 1.0f;
    }
    sum += d2;
    if (is_hot) hot += d2;
    e.per_pixel[i] = static_cast<float>(std::sqrt(d2));
  }
  const double ms = sum / double(n);
  e.rmse_raw = std::sqrt(ms);
  e.hot_share = sum > 0.0 ? hot / sum : 0.0;
  e.rmse = std::sqrt(std::max(0.0, ms - ref.noise_ms));
  {
    double display_sum = 0.0;
    std::vector<int> worst(n);
    for (size_t i = 0; i < n; ++i) {
      int d2 = 0, most = 0;
      for (int c = 0; c < 3; ++c) {
        const int d = int(display_value(image.rgb()[3 * i + c], 1.0f)) -
                      int(display_value(ref.image.rgb()[3 * i + c], 1.0f));
        d2 += d * d;
        most = std::max(most, std::abs(d));
      }
      display_sum += d2;
      worst[i] = most;
    }
    e.display_rmse = std::sqrt(display_sum / double(n));
    std::sort(worst.begin(), worst.end());
    e.display_p999 = worst[size_t(std::floor(0.999 * double(n - 1)))];
  }
  std::vector<float> sorted = e.per_pixel;
  std::sort(sorted.begin(), sorted.end());
  auto quantile = [&](double q) { return double(sorted[size_t(std::floor(q * double(n - 1)))]); };
  e.p99 = quantile(0.99);
  e.p999 = quantile(0.999);
  e.max = sorted.back();
  return e;
}

// --------------------------------------------------------------- file output

// A float32 2-D array in numpy's .npy format, for the plot script.
void write_npy(const fs::path& path, const std::vector<float>& values, uint32_t w, uint32_t h) {
  std::ofstream out(path, std::ios::binary);
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(h) +
                       ", " + std::to_string(w) + "), }";
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  const uint16_t length = static_cast<uint16_t>(header.size());
  out.write("\x93NUMPY\x01\x00", 8);
  out.put(static_cast<char>(length & 0xff));
  out.put(static_cast<char>(length >> 8));
  out << header;
  out.write(reinterpret_cast<const char*>(values.data()),
            static_cast<std::streamsize>(values.size() * sizeof(float)));
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

std::vector<float> as_float(const std::vector<uint32_t>& v) { return {v.begin(), v.end()}; }

// Reads the rows of a CSV written by this program (no quoting needed).
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& path) {
  std::vector<std::map<std::string, std::string>> rows;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return rows;
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::stringstream ss(s);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    return cells;
  };
  const std::vector<std::string> header = split(line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const std::vector<std::string> cells = split(line);
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(std::move(row));
  }
  return rows;
}

// Appends rows to a CSV, replacing earlier rows with the same key (so a study
// rerun with other settings adds to what DIR holds instead of wiping it).
class CsvTable {
 public:
  CsvTable(fs::path path, std::vector<std::string> columns, std::vector<std::string> key)
      : path_(std::move(path)), columns_(std::move(columns)), key_(std::move(key)) {
    if (fs::exists(path_)) rows_ = read_csv(path_);
  }
  void put(std::map<std::string, std::string> row) {
    auto same = [&](const std::map<std::string, std::string>& r) {
      for (const std::string& k : key_) {
        auto a = r.find(k);
        auto b = row.find(k);
        if ((a == r.end()) != (b == row.end()) || (a != r.end() && a->second != b->second))
          return false;
      }
      return true;
    };
    std::erase_if(rows_, same);
    rows_.push_back(std::move(row));
    save();
  }
  const std::vector<std::map<std::string, std::string>>& rows() const { return rows_; }

 private:
  void save() const {
    write_file_atomically(path_, [&](const fs::path& temporary) {
      std::ofstream out(temporary);
      for (size_t i = 0; i < columns_.size(); ++i) out << (i ? "," : "") << columns_[i];
      out << "\n";
      for (const auto& row : rows_) {
        for (size_t i = 0; i < columns_.size(); ++i) {
          auto it = row.find(columns_[i]);
          out << (i ? "," : "") << (it == row.end() ? "" : it->second);
        }
        out << "\n";
      }
      if (!out) throw std::runtime_error(path_.string() + ": cannot write");
    });
  }
  fs::path path_;
  std::vector<std::string> columns_, key_;
  std::vector<std::map<std::string, std::string>> rows_;
};

std::string num(double v, int precision = 6) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

// ------------------------------------------------------------------ options

struct Options {
  fs::path scene_file;
  std::optional<fs::path> config;
  std::optional<fs::path> reference_file;
  uint32_t reference_spp = 0;
  uint32_t reference_passes = 16;
  uint64_t reference_seed = 0x5eedf00dULL;
  uint32_t width = 320, height = 240;
  uint32_t block_width = 32, block_height = 32;
  uint32_t bounces = 5;
  Roulette roulette = RenderParams{}.roulette;
  uint64_t seed = 1;
  uint32_t threads = 1;
  uint32_t repeat = 1;
  fs::path out;
  std::string name;
  std::vector<std::string> studies{"fixed", "adaptive", "equal-time"};
  std::vector<uint32_t> fixed_spp{1, 2, 4, 8, 16, 32, 64, 128, 256};
  std::vector<std::string> methods{"snr", "contrast", "halfbuffer", "interval"};
  std::vector<uint32_t> max_spp{16, 64, 256};
  std::vector<double> ci{0.9999};
  std::vector<float> stop_ranges{RenderParams{}.stop_range};
  std::vector<uint32_t> equal_time_spp;  // default: the largest --max-spp
  std::vector<double> target_errors;     // estimate study: interval runs to these targets
  std::vector<double> time_limits{1.0, 3.0, 10.0};  // time-limit study: seconds per frame
  double ray_clock = 0.0;  // time-limit study: rays per second of a client's clock (0: wall clock)
  bool plot = true;
  std::string python = "python3";
  fs::path plot_script = fs::path(DTRACER_SOURCE_DIR) / "bench" / "accuracy" / "plot_accuracy.py";
};

bool has_study(const Options& o, const std::string& s) {
  return std::find(o.studies.begin(), o.studies.end(), s) != o.studies.end();
}

RenderParams base_params(const Options& o, const Scene& scene) {
  RenderParams p;  // what the server sends: dtracer_server --algorithm pt, defaults otherwise
  p.width = o.width;
  p.height = o.height;
  p.block_width = o.block_width;
  p.block_height = o.block_height;
  p.algorithm = Algorithm::kPathTracing;
  p.bounces = o.bounces;
  p.roulette = o.roulette;
  p.seed = o.seed;
  p.camera = initial_camera(scene, o.width, o.height);
  return p;
}

// ------------------------------------------------------------------ studies

void keep_least_time(Frame& f, const Frame& again) {
  f.wall = std::min(f.wall, again.wall);
  f.cpu = std::min(f.cpu, again.cpu);
}

// Renders --repeat times (the same image every time: same seed) and keeps
// the smallest wall and CPU times, the usual estimate on a shared machine.
template <class Render>
Frame repeated(const Options& o, Render&& render) {
  Frame f = render();
  for (uint32_t i = 1; i < o.repeat; ++i) keep_least_time(f, render());
  return f;
}

Reference load_or_render_reference(const Options& o, const Loaded& s) {
  Reference ref;
  if (o.reference_file) {
    ref.image = read_linear_image(*o.reference_file);
    ref.source = o.reference_file->string();
    std::cerr << "reference: " << ref.source << " (its noise is not known, not subtracted)\n";
    return ref;
  }
  std::ostringstream key;
  key << "reference-" << o.name << "-" << o.width << "x" << o.height << "-b" << o.bounces << "-"
      << o.reference_spp << "spp-" << o.reference_passes << "passes-seed" << o.reference_seed;
  const fs::path image_path = o.out / (key.str() + ".exr");
  const fs::path var_path = o.out / (key.str() + "-variance.exr");
  if (fs::exists(image_path) && fs::exists(var_path)) {
    ref.image = read_linear_image(image_path);
    const FrameImage var = read_linear_image(var_path);
    ref.variance = var.rgb();
    std::cerr << "reference: cached " << image_path.string() << "\n";
  } else {
    RenderParams p = base_params(o, s.scene());
    p.spp = o.reference_spp;
    p.seed = o.reference_seed;
    std::cerr << "reference: rendering " << o.reference_spp << " spp in " << o.reference_passes
              << " passes (seeds " << p.seed << " + k) ...\n";
    Frame f = render_reference(s, p, o.reference_passes, o.threads);
    std::cerr << "reference: " << num(f.wall, 4) << " s wall, " << num(f.cpu, 4) << " s CPU\n";
    write_image(image_path, f.image, 1.0f);
    FrameImage var(o.width, o.height);
    const BlockGrid whole(o.width, o.height, o.width, o.height);
    var.set_block(whole.block(0), BlockRadiance{f.variance, f.image.samples(), {}});
    write_image(var_path, var, 1.0f);
    ref.image = std::move(f.image);
    ref.variance = std::move(f.variance);
  }
  double sum = 0.0;
  for (float v : ref.variance) sum += v;
  ref.noise_ms = sum / (double(o.width) * o.height);
  ref.source = image_path.string();
  std::cerr << "reference: own RMS noise " << num(std::sqrt(ref.noise_ms), 4) << "\n";
  return ref;
}

const std::vector<std::string> kFixedColumns = {
    "scene",     "width",        "height",       "threads",   "repeat", "spp",  "avg_spp",
    "wall_s",    "cpu_s",        "rmse",         "rmse_raw",  "p99",    "p999", "max_err",
    "hot_share", "display_rmse", "display_p999", "ref_noise", "rays"};
const std::vector<std::string> kAdaptiveColumns = {
    "scene", "width", "height", "threads", "repeat", "method", "max_spp", "ci", "stop_range", "pilot",
    "avg_spp", "median_spp", "frac_at_max", "frac_at_min", "wall_s", "cpu_s", "rounds",
    "rmse", "rmse_raw", "p99", "p999", "max_err", "hot_share", "display_rmse", "display_p999",
    "below_min_pixels", "pilot_only_blocks",
    "pilot_only_blocks_min_above_pilot", "min_block_min", "max_block_min", "mean_block_min",
    "overhead_cpu_s", "stop_checks", "overhead_us_per_check", "run_id"};
const std::vector<std::string> kEqualColumns = {
    "scene", "method", "max_spp", "ci", "stop_range", "adaptive_wall_s", "adaptive_cpu_s",
    "adaptive_avg_spp", "adaptive_rmse", "adaptive_p999", "adaptive_max",
    "adaptive_display_rmse", "adaptive_display_p999", "fixed_spp", "fixed_wall_s", "fixed_cpu_s",
    "fixed_rmse", "fixed_p999", "fixed_max", "fixed_display_rmse", "fixed_display_p999",
    "rmse_ratio", "ratio_at_cpu", "ratio_at_wall", "run_id", "adaptive_rays", "rays_fixed_spp",
    "rays_fixed_rmse", "ratio_at_rays"};
const std::vector<std::string> kTimeLimitColumns = {
    "scene", "threads", "time_limit", "mode", "max_spp", "wall_s", "cpu_s", "avg_spp", "min_spp",
    "max_spp_taken", "rmse", "estimated_rmse", "fixed_rmse_at_cpu", "ratio_at_cpu",
    "fixed_rmse_at_wall", "ratio_at_wall", "rays", "fixed_rmse_at_rays", "ratio_at_rays",
    "frame_fixed_spp", "frame_fixed_rmse", "ratio_to_frame"};
const std::vector<std::string> kTimeColumns = {
    "scene", "method", "max_spp", "ci", "stop_range", "avg_spp", "wall_s", "cpu_s", "rmse",
    "fixed_rmse_at_wall", "ratio_wall", "fixed_rmse_at_cpu", "ratio_cpu", "fixed_rmse_at_spp",
    "ratio_spp"};

std::string run_id(const std::string& method, uint32_t spp, double ci, float stop_range) {
  std::ostringstream s;
  s << method << "-" << spp;
  if (uses_confidence_interval(*pilot_method_from_name(method))) s << "-ci" << ci;
  s << "-s" << stop_range;
  return s.str();
}

// The frame itself (linear EXR) beside its maps: bench/peer/peer_compare.py measures
// it against another renderer's reference.
void save_maps(const Options& o, const std::string& id, const Frame& f, const ErrorStats& e) {
  const fs::path dir = o.out / "maps";
  fs::create_directories(dir);
  write_image(dir / (id + ".exr"), f.image, 1.0f);
  write_npy(dir / (id + "-spp.npy"), as_float(f.image.samples()), o.width, o.height);
  write_npy(dir / (id + "-err.npy"), e.per_pixel, o.width, o.height);
}

// The error columns every measured frame's row carries.
void put_error_columns(std::map<std::string, std::string>& row, const ErrorStats& e) {
  row.insert({{"rmse", num(e.rmse)},
              {"rmse_raw", num(e.rmse_raw)},
              {"p99", num(e.p99)},
              {"p999", num(e.p999)},
              {"max_err", num(e.max)},
              {"hot_share", num(e.hot_share)},
              {"display_rmse", num(e.display_rmse)},
              {"display_p999", num(e.display_p999)}});
}

std::map<std::string, std::string> fixed_row(const Options& o, uint32_t spp, const Frame& f,
                                             const ErrorStats& e, const Reference& ref) {
  std::map<std::string, std::string> row{
      {"scene", o.name},
      {"width", std::to_string(o.width)},
      {"height", std::to_string(o.height)},
      {"threads", std::to_string(o.threads)},
      {"repeat", std::to_string(o.repeat)},
      {"spp", std::to_string(spp)},
      {"avg_spp", num(double(f.samples) / (double(o.width) * o.height))},
      {"wall_s", num(f.wall)},
      {"cpu_s", num(f.cpu)},
      {"ref_noise", num(std::sqrt(ref.noise_ms))},
      {"rays", std::to_string(f.rays)}};
  put_error_columns(row, e);
  return row;
}

void study_fixed(const Options& o, const Loaded& s, const Reference& ref) {
  CsvTable table(o.out / "accuracy_fixed.csv", kFixedColumns, {"scene", "spp"});
  for (uint32_t spp : o.fixed_spp) {
    RenderParams p = base_params(o, s.scene());
    p.spp = spp;
    const Frame f = repeated(o, [&] { return render_fixed(s, p, o.threads); });
    const ErrorStats e = error_against(f.image, ref);
    std::cerr << "fixed " << spp << " spp: " << num(f.wall, 4) << " s wall, " << num(f.cpu, 4)
              << " s CPU, RMSE " << num(e.rmse, 5) << "\n";
    table.put(fixed_row(o, spp, f, e, ref));
    save_maps(o, "fixed-" + std::to_string(spp), f, e);
  }
  // Least-squares slope of log RMSE over log spp.
  double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
  for (const auto& row : table.rows()) {
    if (row.at("scene") != o.name) continue;
    const double x = std::log(std::stod(row.at("spp"))), y = std::log(std::stod(row.at("rmse")));
    sx += x, sy += y, sxx += x * x, sxy += x * y, n += 1;
  }
  if (n >= 2) {
    const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    std::cerr << "fixed: log-log slope of RMSE vs spp = " << num(slope, 4) << " (-0.5 unbiased)\n";
    std::ofstream(o.out / "accuracy_fixed_slope.txt") << o.name << " slope " << num(slope, 5)
                                                       << "\n";
  }
}

// The fixed curve of DIR as (spp, wall, cpu, rmse, rays), sorted by spp;
// rays 0 in a curve written before they were counted.
struct FixedPoint {
  double spp, wall, cpu, rmse, rays;
};
std::vector<FixedPoint> fixed_curve(const Options& o) {
  std::vector<FixedPoint> curve;
  for (const auto& row : read_csv(o.out / "accuracy_fixed.csv")) {
    if (row.at("scene") != o.name) continue;
    const auto rays = row.find("rays");
    curve.push_back({std::stod(row.at("spp")), std::stod(row.at("wall_s")),
                     std::stod(row.at("cpu_s")), std::stod(row.at("rmse")),
                     rays != row.end() && !rays->second.empty() ? std::stod(rays->second) : 0.0});
  }
  std::sort(curve.begin(), curve.end(),
            [](const FixedPoint& a, const FixedPoint& b) { return a.spp < b.spp; });
  return curve;
}

// Piecewise log-log interpolation of y(x) through sorted points; extrapolates
// from the end segments.
double interpolate_loglog(const std::vector<std::pair<double, double>>& pts, double x) {
  if (pts.size() < 2) return std::nan("");
  size_t i = 1;
  while (i + 1 < pts.size() && pts[i].first < x) ++i;
  const auto [x0, y0] = pts[i - 1];
  const auto [x1, y1] = pts[i];
  const double t = (std::log(x) - std::log(x0)) / (std::log(x1) - std::log(x0));
  return std::exp(std::log(y0) + t * (std::log(y1) - std::log(y0)));
}

std::vector<std::pair<double, double>> column_pairs(const std::vector<FixedPoint>& curve,
                                                    double FixedPoint::*x,
                                                    double FixedPoint::*y) {
  std::vector<std::pair<double, double>> pts;
  for (const FixedPoint& p : curve) pts.emplace_back(p.*x, p.*y);
  std::sort(pts.begin(), pts.end());
  return pts;
}

struct AdaptiveRun {
  std::string method, id;
  uint32_t max_spp;
  double ci;
  float stop_range;
  Frame frame;
  ErrorStats error;
  RenderParams params;
};

void study_adaptive(const Options& o, const Loaded& s, const Reference& ref,
                    std::vector<AdaptiveRun>& runs) {
  CsvTable table(o.out / "accuracy_adaptive.csv", kAdaptiveColumns, {"scene", "run_id"});
  const std::vector<FixedPoint> curve = fixed_curve(o);
  // CPU seconds per sample of fixed sampling, from the fixed study's largest run.
  const double cpu_per_sample =
      curve.empty() ? std::nan("")
                    : curve.back().cpu / (curve.back().spp * double(o.width) * o.height);
  for (const std::string& method_name : o.methods) {
    const PilotMethod method = *pilot_method_from_name(method_name);
    const bool uses_ci = uses_confidence_interval(method);
    for (uint32_t max_spp : o.max_spp) {
      for (double ci : uses_ci ? o.ci : std::vector<double>{RenderParams{}.confidence}) {
        for (float stop_range : o.stop_ranges) {
          RenderParams p = base_params(o, s.scene());
          p.spp = max_spp;
          p.pilot = method;
          p.confidence = ci;
          p.stop_range = stop_range;
          AdaptiveRun run{method_name, run_id(method_name, max_spp, ci, stop_range), max_spp,
                          ci, stop_range,
                          repeated(o, [&] { return render_adaptive(s, p, o.threads); }), {}, p};
          const Frame& f = run.frame;
          run.error = error_against(f.image, ref);
          const ErrorStats& e = run.error;
          // Checks: no pixel below its block's minimum, no block at the pilot only.
          const BlockGrid grid = block_grid(p);
          const uint32_t pilot = pilot_samples(max_spp);
          uint64_t below = 0;
          uint32_t pilot_only = 0, pilot_only_min_above = 0;
          for (uint32_t b = 0; b < grid.block_count(); ++b) {
            const Block block = grid.block(b);
            uint32_t most = 0;
            for (uint32_t y = block.y; y < block.y + block.height; ++y) {
              for (uint32_t x = block.x; x < block.x + block.width; ++x) {
                const uint32_t n = f.image.samples()[size_t{y} * p.width + x];
                if (n < f.minima[b]) ++below;
                most = std::max(most, n);
              }
            }
            if (most <= pilot && pilot < max_spp) {
              ++pilot_only;
              if (f.minima[b] > pilot) ++pilot_only_min_above;
            }
          }
          std::vector<uint32_t> counts = f.image.samples();
          std::sort(counts.begin(), counts.end());
          const double pixels = double(counts.size());
          const double at_max = double(std::count(counts.begin(), counts.end(), max_spp)) / pixels;
          uint64_t at_min = 0;
          for (uint32_t b = 0; b < grid.block_count(); ++b) {
            const Block block = grid.block(b);
            for (uint32_t y = block.y; y < block.y + block.height; ++y)
              for (uint32_t x = block.x; x < block.x + block.width; ++x)
                at_min += f.image.samples()[size_t{y} * p.width + x] == f.minima[b];
          }
          const double mean_min =
              std::accumulate(f.minima.begin(), f.minima.end(), 0.0) / double(f.minima.size());
          const double overhead = f.cpu - double(f.samples) * cpu_per_sample;
          const uint64_t checks = f.stop_checks;
          std::cerr << run.id << ": avg " << num(double(f.samples) / pixels, 4) << " spp, "
                    << num(f.wall, 4) << " s wall, " << num(f.cpu, 4) << " s CPU, "
                    << f.rounds << " rounds, RMSE " << num(e.rmse, 5) << ", below-min "
                    << below << ", pilot-only blocks " << pilot_only << "\n";
          std::map<std::string, std::string> row{
                     {"scene", o.name},
                     {"width", std::to_string(o.width)},
                     {"height", std::to_string(o.height)},
                     {"threads", std::to_string(o.threads)},
                     {"repeat", std::to_string(o.repeat)},
                     {"method", method_name},
                     {"max_spp", std::to_string(max_spp)},
                     {"ci", uses_ci ? num(ci, 8) : ""},
                     {"stop_range", num(stop_range)},
                     {"pilot", std::to_string(pilot)},
                     {"avg_spp", num(double(f.samples) / pixels)},
                     {"median_spp", std::to_string(counts[counts.size() / 2])},
                     {"frac_at_max", num(at_max)},
                     {"frac_at_min", num(double(at_min) / pixels)},
                     {"wall_s", num(f.wall)},
                     {"cpu_s", num(f.cpu)},
                     {"rounds", std::to_string(f.rounds)},
                     {"below_min_pixels", std::to_string(below)},
                     {"pilot_only_blocks", std::to_string(pilot_only)},
                     {"pilot_only_blocks_min_above_pilot", std::to_string(pilot_only_min_above)},
                     {"min_block_min", std::to_string(*std::min_element(f.minima.begin(), f.minima.end()))},
                     {"max_block_min", std::to_string(*std::max_element(f.minima.begin(), f.minima.end()))},
                     {"mean_block_min", num(mean_min)},
                     {"overhead_cpu_s", num(overhead)},
                     {"stop_checks", std::to_string(checks)},
                     {"overhead_us_per_check", num(checks ? 1e6 * overhead / double(checks) : 0.0)},
                     {"run_id", run.id}};
          put_error_columns(row, e);
          table.put(row);
          save_maps(o, run.id, f, e);
          {
            std::ofstream minima_file(o.out / "maps" / (run.id + "-minima.csv"));
            minima_file << "block,minimum,metric\n";
            for (uint32_t b = 0; b < f.minima.size(); ++b)
              minima_file << b << "," << f.minima[b] << ","
                          << (f.metrics.empty() ? std::string() : num(f.metrics[b])) << "\n";
          }
          runs.push_back(std::move(run));
        }
      }
    }
  }
}

void study_equal_time(const Options& o, const Loaded& s, const Reference& ref,
                      const std::vector<AdaptiveRun>& runs) {
  const std::vector<FixedPoint> curve = fixed_curve(o);
  if (curve.size() < 2) {
    std::cerr << "equal-time: needs the fixed study in " << o.out.string() << "\n";
    return;
  }
  CsvTable table(o.out / "accuracy_equal_time.csv", kEqualColumns, {"scene", "run_id"});
  const std::vector<uint32_t> wanted =
      o.equal_time_spp.empty() ? std::vector<uint32_t>{*std::max_element(o.max_spp.begin(),
                                                                         o.max_spp.end())}
                               : o.equal_time_spp;
  // spp as a function of CPU time (linear in spp; CPU time is steadier than
  // wall time on a shared machine).
  const auto spp_of_cpu = column_pairs(curve, &FixedPoint::cpu, &FixedPoint::spp);
  for (const AdaptiveRun& run : runs) {
    if (std::find(wanted.begin(), wanted.end(), run.max_spp) == wanted.end()) continue;
    RenderParams p = base_params(o, s.scene());
    p.spp = std::max<uint32_t>(
        1, static_cast<uint32_t>(std::lround(interpolate_loglog(spp_of_cpu, run.frame.cpu))));
    // Both are timed --repeat times in alternation, so that the VM's drift
    // (several per cent over seconds, more when its host is busy) hits them
    // alike; each keeps its least time of the alternation.
    Frame adaptive = run.frame;
    auto time_alternately = [&] {
      adaptive = render_adaptive(s, run.params, o.threads);
      Frame fixed = render_fixed(s, p, o.threads);
      for (uint32_t i = 1; i < o.repeat; ++i) {
        keep_least_time(adaptive, render_adaptive(s, run.params, o.threads));
        keep_least_time(fixed, render_fixed(s, p, o.threads));
      }
      return fixed;
    };
    Frame f = time_alternately();
    // The machine's speed drifts between the fixed study and now: if the
    // fixed render missed the adaptive run's CPU time by more than 5 %, scale
    // its spp by the miss (CPU time is linear in spp) and time both again.
    if (std::abs(f.cpu / adaptive.cpu - 1.0) > 0.05) {
      const auto again =
          std::max<uint32_t>(1, static_cast<uint32_t>(std::lround(p.spp * adaptive.cpu / f.cpu)));
      if (again != p.spp) {
        p.spp = again;
        f = time_alternately();
      }
    }
    const ErrorStats e = error_against(f.image, ref);
    std::cerr << "equal-time " << run.id << ": fixed " << p.spp << " spp, " << num(f.cpu, 4)
              << " s CPU (adaptive " << num(adaptive.cpu, 4) << "), RMSE " << num(e.rmse, 5)
              << " vs adaptive " << num(run.error.rmse, 5) << "\n";
    // Equal work counted in rays instead of seconds: the fixed spp that
    // traces as many rays as the adaptive frame (fixed sampling's rays grow
    // in proportion to spp). Deterministic, so a busy host cannot move it; it
    // leaves out what the adaptive rounds cost besides tracing.
    RenderParams by_rays = p;
    by_rays.spp = std::max<uint32_t>(
        1, static_cast<uint32_t>(std::lround(p.spp * double(adaptive.rays) / double(f.rays))));
    const ErrorStats e_rays =
        by_rays.spp == p.spp ? e : error_against(render_fixed(s, by_rays, o.threads).image, ref);
    std::cerr << "equal-rays " << run.id << ": fixed " << by_rays.spp << " spp, RMSE "
              << num(e_rays.rmse, 5) << " (" << adaptive.rays << " rays)\n";
    table.put({{"scene", o.name},
               {"method", run.method},
               {"max_spp", std::to_string(run.max_spp)},
               {"ci", uses_confidence_interval(run.params.pilot) ? num(run.ci, 8) : ""},
               {"stop_range", num(run.stop_range)},
               {"adaptive_wall_s", num(adaptive.wall)},
               {"adaptive_cpu_s", num(adaptive.cpu)},
               {"adaptive_avg_spp", num(double(run.frame.samples) / (double(o.width) * o.height))},
               {"adaptive_rmse", num(run.error.rmse)},
               {"adaptive_p999", num(run.error.p999)},
               {"adaptive_max", num(run.error.max)},
               {"adaptive_display_rmse", num(run.error.display_rmse)},
               {"adaptive_display_p999", num(run.error.display_p999)},
               {"fixed_spp", std::to_string(p.spp)},
               {"fixed_wall_s", num(f.wall)},
               {"fixed_cpu_s", num(f.cpu)},
               {"fixed_rmse", num(e.rmse)},
               {"fixed_p999", num(e.p999)},
               {"fixed_max", num(e.max)},
               {"fixed_display_rmse", num(e.display_rmse)},
               {"fixed_display_p999", num(e.display_p999)},
               {"rmse_ratio", num(run.error.rmse / e.rmse)},
               {"run_id", run.id},
               {"adaptive_rays", std::to_string(adaptive.rays)},
               {"rays_fixed_spp", std::to_string(by_rays.spp)},
               {"rays_fixed_rmse", num(e_rays.rmse)},
               {"ratio_at_rays", num(run.error.rmse / e_rays.rmse)}});
    save_maps(o, "equal-" + run.id + "-fixed", f, e);
  }
}

// Least-squares power law log y = a + b log x through the points with
// x >= x_min, evaluated at x: timings on a shared machine are noisy, and a
// fit over the whole curve is steadier than a segment between two of them.
struct PowerLaw {
  double a = std::nan(""), b = std::nan("");  // log y = a + b log x
  double at(double x) const { return std::exp(a + b * std::log(x)); }
};

PowerLaw fit_power_law(const std::vector<std::pair<double, double>>& pts) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
  for (const auto& [px, py] : pts) {
    const double lx = std::log(px), ly = std::log(py);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly, n += 1;
  }
  if (n < 2) return {};
  PowerLaw law;
  law.b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  law.a = (sy - law.b * sx) / n;
  return law;
}

double power_law_at(const std::vector<std::pair<double, double>>& pts, double x) {
  return fit_power_law(pts).at(x);
}

// accuracy_equal_time.csv's ratio_at_cpu and ratio_at_wall: the direct fixed
// render rarely takes exactly the adaptive run's time (the VM's speed drifts
// by 10 % from one render to the next), so its RMSE is carried to that time
// along the slope b of the fixed runs' power law, RMSE ~ time^b.
void write_matched_ratios(const Options& o, double cpu_slope, double wall_slope) {
  const fs::path path = o.out / "accuracy_equal_time.csv";
  if (!fs::exists(path)) return;
  CsvTable table(path, kEqualColumns, {"scene", "run_id"});
  auto matched = [](const std::map<std::string, std::string>& row, const std::string& time,
                    double slope) {
    const double fixed_at_adaptive_time =
        std::stod(row.at("fixed_rmse")) *
        std::pow(std::stod(row.at("adaptive_" + time)) / std::stod(row.at("fixed_" + time)), slope);
    return num(std::stod(row.at("adaptive_rmse")) / fixed_at_adaptive_time);
  };
  const std::vector<std::map<std::string, std::string>> rows = table.rows();  // put() reorders
  for (std::map<std::string, std::string> row : rows) {
    row["ratio_at_cpu"] = matched(row, "cpu_s", cpu_slope);
    row["ratio_at_wall"] = matched(row, "wall_s", wall_slope);
    table.put(std::move(row));
  }
}

// accuracy_time.csv: every adaptive run of DIR against the fixed curve at the
// same wall time and CPU time (power law fitted to the fixed runs of >= 16
// spp) and at the same average spp (piecewise log-log, deterministic); and
// the equal-time rows' ratio_at_cpu.
void write_time_table(const Options& o) {
  std::vector<FixedPoint> curve = fixed_curve(o);
  if (curve.size() < 2 || !fs::exists(o.out / "accuracy_adaptive.csv")) return;
  const auto by_spp = column_pairs(curve, &FixedPoint::spp, &FixedPoint::rmse);
  std::erase_if(curve, [](const FixedPoint& p) { return p.spp < 16; });
  const auto by_wall = column_pairs(curve, &FixedPoint::wall, &FixedPoint::rmse);
  const auto by_cpu = column_pairs(curve, &FixedPoint::cpu, &FixedPoint::rmse);
  write_matched_ratios(o, fit_power_law(by_cpu).b, fit_power_law(by_wall).b);
  CsvTable table(o.out / "accuracy_time.csv", kTimeColumns,
                 {"scene", "method", "max_spp", "ci", "stop_range"});
  for (const auto& row : read_csv(o.out / "accuracy_adaptive.csv")) {
    if (row.at("scene") != o.name) continue;
    const double wall = std::stod(row.at("wall_s")), cpu = std::stod(row.at("cpu_s"));
    const double spp = std::stod(row.at("avg_spp")), rmse = std::stod(row.at("rmse"));
    const double at_wall = power_law_at(by_wall, wall);
    const double at_cpu = power_law_at(by_cpu, cpu);
    const double at_spp = interpolate_loglog(by_spp, spp);
    table.put({{"scene", o.name},
               {"method", row.at("method")},
               {"max_spp", row.at("max_spp")},
               {"ci", row.at("ci")},
               {"stop_range", row.at("stop_range")},
               {"avg_spp", row.at("avg_spp")},
               {"wall_s", row.at("wall_s")},
               {"cpu_s", row.at("cpu_s")},
               {"rmse", row.at("rmse")},
               {"fixed_rmse_at_wall", num(at_wall)},
               {"ratio_wall", num(rmse / at_wall)},
               {"fixed_rmse_at_cpu", num(at_cpu)},
               {"ratio_cpu", num(rmse / at_cpu)},
               {"fixed_rmse_at_spp", num(at_spp)},
               {"ratio_spp", num(rmse / at_spp)}});
  }
}

// What one stopping test costs, on synthetic pixels of n samples (display
// values uniform in [0.2, 0.8], so the CI test computes its quantile and the
// first channel fails), against the CPU cost of one camera sample.
// How far the frames' own error estimate (core/frame/error_estimate.h, what
// the server reports and the EXR's variance channel holds) is from the error
// measured against the reference, for fixed sampling at --fixed-spp, every
// --methods x --max-spp, and interval at the largest --max-spp with each
// --target-error. Besides the frame's ratio: the share of pixels whose
// squared error is within four times their estimate (two standard
// deviations), and the ratio over the 1 % of pixels of the largest estimate,
// where a firefly's pixel lands when its samples saw it.
void study_estimate(const Options& o, const Loaded& s, const Reference& ref) {
  CsvTable table(o.out / "accuracy_estimate.csv",
                 {"scene", "mode", "spp", "target_error", "avg_spp", "estimated_rmse", "rmse",
                  "ratio", "rmse_raw", "ref_noise", "within_2sigma", "top1_ratio"},
                 {"scene", "mode", "spp", "target_error"});
  struct Run {
    std::string mode;
    RenderParams params;
  };
  std::vector<Run> plan;
  for (uint32_t spp : o.fixed_spp) {
    RenderParams p = base_params(o, s.scene());
    p.spp = spp;
    plan.push_back({"fixed", p});
  }
  for (const std::string& method : o.methods) {
    for (uint32_t spp : o.max_spp) {
      RenderParams p = base_params(o, s.scene());
      p.spp = spp;
      p.pilot = *pilot_method_from_name(method);
      plan.push_back({method, p});
    }
  }
  for (double target : o.target_errors) {
    RenderParams p = base_params(o, s.scene());
    p.spp = *std::max_element(o.max_spp.begin(), o.max_spp.end());
    p.pilot = PilotMethod::kInterval;
    p.target_error = target;
    plan.push_back({"interval", p});
  }
  for (const Run& run : plan) {
    const Frame f = render_frame(s, run.params, o.threads);
    const ErrorStats e = error_against(f.image, ref);
    const FrameImage& image = f.image;
    const size_t n = image.samples().size();
    // Per pixel: the squared error with the reference's own noise taken out.
    std::vector<std::pair<float, double>> by_estimate;  // (estimate, squared error)
    size_t within = 0, estimated = 0;
    for (size_t i = 0; i < n; ++i) {
      if (image.samples()[i] < 2) continue;
      const double d2 = double(e.per_pixel[i]) * e.per_pixel[i];
      const double noise = ref.variance.empty() ? 0.0
                                                : double(ref.variance[3 * i]) +
                                                      ref.variance[3 * i + 1] +
                                                      ref.variance[3 * i + 2];
      by_estimate.emplace_back(image.variance()[i], d2 - noise);
      within += d2 <= 4.0 * (double(image.variance()[i]) + noise);
      ++estimated;
    }
    std::sort(by_estimate.begin(), by_estimate.end(),
              [](const auto& a, const auto& b) { return a.first > b.first; });
    double top_estimate = 0.0, top_error = 0.0;
    for (size_t i = 0; i < std::max<size_t>(1, by_estimate.size() / 100) && i < by_estimate.size();
         ++i) {
      top_estimate += by_estimate[i].first;
      top_error += by_estimate[i].second;
    }
    const double estimate = image.estimated_rmse();
    const double avg_spp = double(f.samples) / double(n);
    std::cerr << "estimate " << run.mode << " " << run.params.spp << " spp"
              << (run.params.target_error > 0 ? " target " + num(run.params.target_error) : "")
              << ": avg " << num(avg_spp, 4) << " spp, estimated RMSE " << num(estimate, 4)
              << ", measured " << num(e.rmse, 4) << " (ratio " << num(estimate / e.rmse, 3)
              << ")\n";
    table.put({{"scene", o.name},
               {"mode", run.mode},
               {"spp", std::to_string(run.params.spp)},
               {"target_error", num(run.params.target_error)},
               {"avg_spp", num(avg_spp)},
               {"estimated_rmse", num(estimate)},
               {"rmse", num(e.rmse)},
               {"ratio", num(estimate / e.rmse)},
               {"rmse_raw", num(e.rmse_raw)},
               {"ref_noise", num(std::sqrt(ref.noise_ms))},
               {"within_2sigma", num(estimated ? double(within) / double(estimated) : 0.0)},
               {"top1_ratio", num(top_error > 0 ? std::sqrt(top_estimate / top_error) : 0.0)}});
  }
}

// Time-limited frames (--time-limit T for each of --time-limits) of each
// --methods at the largest --max-spp, and fixed sampling cut by the same
// clock (--psm off --time-limit T), against fixed sampling run to its end at
// the same time: the fixed study's curve in DIR, interpolated log-log at the
// time-limited frame's CPU time (and, beside it, its wall time and its rays);
// and against a fixed frame rendered with as many rays.
void study_time_limit(const Options& o, const Loaded& s, const Reference& ref) {
  const std::vector<FixedPoint> curve = fixed_curve(o);
  if (curve.size() < 2) {
    std::cerr << "time-limit: needs the fixed study in " << o.out.string() << "\n";
    return;
  }
  const auto at_cpu = column_pairs(curve, &FixedPoint::cpu, &FixedPoint::rmse);
  const auto at_wall = column_pairs(curve, &FixedPoint::wall, &FixedPoint::rmse);
  // Equal rays: the work itself, which the host's drifting speed (between
  // the fixed curve's hour and this frame's) does not move; it leaves out
  // the cost of judging and allocating, which equal CPU counts.
  const bool counted_rays =
      std::all_of(curve.begin(), curve.end(), [](const FixedPoint& p) { return p.rays > 0; });
  const auto at_rays = column_pairs(curve, &FixedPoint::rays, &FixedPoint::rmse);
  const auto spp_at_rays = column_pairs(curve, &FixedPoint::rays, &FixedPoint::spp);
  // The fixed frame a user would render in the same time: as many rays, at
  // whatever spp that is. The curve's points are powers of two, whose nets
  // are whole in every pixel; between them a real frame's error lies above
  // the log-log line (§2.8), so the curve is the stricter mark.
  auto fixed_frame_of_equal_rays = [&](const Frame& f) {
    RenderParams p = base_params(o, s.scene());
    p.spp = std::max<uint32_t>(
        1, static_cast<uint32_t>(std::lround(interpolate_loglog(spp_at_rays, double(f.rays)))));
    return std::pair{p.spp, error_against(render_fixed(s, p, o.threads).image, ref).rmse};
  };
  CsvTable table(o.out / "accuracy_time_limit.csv", kTimeLimitColumns,
                 {"scene", "threads", "time_limit", "mode", "max_spp"});
  const uint32_t max_spp = *std::max_element(o.max_spp.begin(), o.max_spp.end());
  std::vector<std::string> modes = o.methods;
  modes.push_back("off");  // fixed sampling cut by the clock
  for (double limit : o.time_limits) {
    for (const std::string& mode : modes) {
      RenderParams p = base_params(o, s.scene());
      p.spp = max_spp;
      p.pilot = *pilot_method_from_name(mode);
      p.time_limit = limit;
      const Frame f = render_frame(s, p, o.threads, o.ray_clock);
      const ErrorStats e = error_against(f.image, ref);
      const auto [least, most] =
          std::minmax_element(f.image.samples().begin(), f.image.samples().end());
      const double avg_spp = double(f.samples) / double(f.image.samples().size());
      const double fixed_cpu = interpolate_loglog(at_cpu, f.cpu);
      const double fixed_wall = interpolate_loglog(at_wall, f.wall);
      const double fixed_rays =
          counted_rays ? interpolate_loglog(at_rays, double(f.rays)) : std::nan("");
      save_maps(o, "time-limit-" + mode + "-" + num(limit, 3) + "s-t" + std::to_string(o.threads),
                f, e);
      const auto [frame_spp, frame_rmse] = counted_rays && mode != "off"
                                               ? fixed_frame_of_equal_rays(f)
                                               : std::pair{0u, std::nan("")};
      std::cerr << "time limit " << num(limit, 3) << " s, " << mode << ": " << num(f.wall, 4)
                << " s wall, " << num(f.cpu, 4) << " s CPU, avg " << num(avg_spp, 4) << " spp ("
                << *least << ".." << *most << "), RMSE " << num(e.rmse, 5)
                << ", fixed at equal CPU " << num(fixed_cpu, 5) << " (ratio "
                << num(e.rmse / fixed_cpu, 3) << "), at equal rays " << num(fixed_rays, 5)
                << " (ratio " << num(e.rmse / fixed_rays, 3) << ")";
      if (frame_spp > 0) {
        std::cerr << ", a fixed frame of " << frame_spp << " spp " << num(frame_rmse, 5)
                  << " (ratio " << num(e.rmse / frame_rmse, 3) << ")";
      }
      std::cerr << "\n";
      table.put({{"scene", o.name},
                 {"threads", std::to_string(o.threads)},
                 {"time_limit", num(limit)},
                 {"mode", mode},
                 {"max_spp", std::to_string(max_spp)},
                 {"wall_s", num(f.wall)},
                 {"cpu_s", num(f.cpu)},
                 {"avg_spp", num(avg_spp)},
                 {"min_spp", std::to_string(*least)},
                 {"max_spp_taken", std::to_string(*most)},
                 {"rmse", num(e.rmse)},
                 {"estimated_rmse", num(f.image.estimated_rmse())},
                 {"fixed_rmse_at_cpu", num(fixed_cpu)},
                 {"ratio_at_cpu", num(e.rmse / fixed_cpu)},
                 {"fixed_rmse_at_wall", num(fixed_wall)},
                 {"ratio_at_wall", num(e.rmse / fixed_wall)},
                 {"rays", std::to_string(f.rays)},
                 {"fixed_rmse_at_rays", num(fixed_rays)},
                 {"ratio_at_rays", num(e.rmse / fixed_rays)},
                 {"frame_fixed_spp", frame_spp > 0 ? std::to_string(frame_spp) : ""},
                 {"frame_fixed_rmse", num(frame_rmse)},
                 {"ratio_to_frame", num(e.rmse / frame_rmse)}});
    }
  }
}

void study_stop_cost(const Options& o) {
  std::ofstream out(o.out / "accuracy_stop_cost.csv");
  out << "n,student_t_quantile_us,confidence_interval_converged_us,half_buffer_converged_us\n";
  SampleRng rng(7, 0, 0, 0);
  for (uint32_t n : {4u, 16u, 64u, 256u}) {
    PixelEstimate pixel;
    for (uint32_t i = 0; i < n; ++i) {
      const float v = 0.2f + 0.6f * rng.uniform();
      pixel.add(glm::vec3(v, v * 0.9f, v * 0.8f), 1.0f, i);
    }
    auto time_us = [](auto&& f, int calls) {  // thread CPU time: the machine is shared
      volatile double sink = 0.0;
      const double start = thread_cpu_seconds();
      for (int i = 0; i < calls; ++i) sink = sink + f(i);
      return 1e6 * (thread_cpu_seconds() - start) / calls;
    };
    const double t = time_us([&](int i) { return student_t_quantile(0.9999 - 1e-12 * (i & 1), n); },
                             20000);
    const double ci = time_us(
        [&](int) { return double(confidence_interval_converged(pixel, 0.9999, 2)); }, 20000);
    const double hb =
        time_us([&](int) { return double(half_buffer_converged(BlockPixels{{&pixel, 1}, 1}, 0, 2)); },
                200000);
    out << n << "," << num(t) << "," << num(ci) << "," << num(hb) << "\n";
    std::cerr << "stop-cost n=" << n << ": student_t_quantile " << num(t, 3)
              << " us, confidence_interval_converged " << num(ci, 3)
              << " us, half_buffer_converged " << num(hb, 3) << " us\n";
  }
}

int run(const Options& o) {
  fs::create_directories(o.out);
  LoadReport report;
  Loaded s;
  Scene scene = load_scene(o.scene_file, o.config ? &*o.config : nullptr, report);
  for (const std::string& w : report.warnings) std::cerr << "warning: " << w << "\n";
  s.session = std::make_unique<ClientSession>(
      s.device, std::move(scene),
      protocol::InitInfo{o.width, o.height, o.block_width, o.block_height});
  if (has_study(o, "stop-cost")) study_stop_cost(o);
  if (o.studies.size() == 1 && has_study(o, "stop-cost")) return 0;
  const Reference ref = load_or_render_reference(o, s);

  write_image(o.out / "reference.png", ref.image, 1.0f);  // to find things in the maps
  if (has_study(o, "fixed")) study_fixed(o, s, ref);
  if (has_study(o, "estimate")) study_estimate(o, s, ref);
  std::vector<AdaptiveRun> runs;
  if (has_study(o, "adaptive") || has_study(o, "equal-time")) study_adaptive(o, s, ref, runs);
  if (has_study(o, "equal-time")) study_equal_time(o, s, ref, runs);
  if (has_study(o, "time-limit")) study_time_limit(o, s, ref);
  write_time_table(o);

  if (o.plot) {
    const std::string command = o.python + " \"" + o.plot_script.string() + "\" \"" +
                                o.out.string() + "\"";
    std::cerr << "plot: " << command << "\n";
    if (std::system(command.c_str()) != 0) {
      std::cerr << "dtracer_accuracy: the plot script failed (bench/accuracy/install-plot.sh installs "
                   "matplotlib); the CSVs are in "
                << o.out.string() << "\n";
      return 1;
    }
  }
  return 0;
}

template <class T>
std::vector<T> parse_list(const std::string& text) {
  std::vector<T> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::istringstream in(item);
    T value;
    if (!(in >> value) || !in.eof()) throw CLI::ValidationError("'" + item + "' in '" + text + "'");
    out.push_back(value);
  }
  if (out.empty()) throw CLI::ValidationError("empty list");
  return out;
}

// The CPU check and the kernel's width, as dtracer_client picks them: the
// eight-lane build runs dtracer_accuracy_avx512 on a CPU with AVX-512.
__attribute__((constructor(101))) void check_the_cpu_and_pick_the_kernel(int, char** argv, char**) {
  run_the_widest_kernel(kBuiltKernel, "dtracer_accuracy", argv);
}

}  // namespace
}  // namespace dtracer

int main(int argc, char** argv) {
  using namespace dtracer;
  Options o;
  CLI::App app{
      "dtracer_accuracy: the speed/accuracy trade of fixed and adaptive sampling (thesis ch. 6).\n"
      "Usage: dtracer_accuracy SCENE.3ds [CONFIG] (--reference REF.exr | --reference-spp N) "
      "--out DIR [options]"};
  std::vector<std::string> positionals;
  std::string size, block = "32x32", reference, studies, fixed_spp, methods, max_spp, ci,
                    stop_ranges, equal_spp, target_errors, time_limits;
  app.add_option("words", positionals, "SCENE.3ds [CONFIG]")->required()->expected(1, 2);
  app.add_option("--reference", reference, "reference image (EXR, linear radiance)");
  app.add_option("--reference-spp", o.reference_spp,
                 "render the reference with N spp (another seed), cached in DIR")
      ->check(CLI::Range(0u, kMaxSpp));
  app.add_option("--reference-passes", o.reference_passes,
                 "independent passes of the rendered reference, for its noise (default 16)")
      ->check(CLI::Range(2u, 1u << 16));
  app.add_option("--reference-seed", o.reference_seed, "seed of the rendered reference's first pass");
  app.add_option("--size", size, "render size WxH (default 320x240)");
  app.add_option("--block", block, "block size WxH (default 32x32)");
  app.add_option("--bounces", o.bounces, "path tracing scattering events B (default 5)")
      ->check(CLI::Range(0u, kMaxBounces));
  std::string roulette{name_of<Roulette>(kRouletteNames, o.roulette)};
  app.add_option("--roulette", roulette,
                 "how paths end: " + name_list<Roulette>(kRouletteNames) + " (default " +
                     roulette + "; the reference does not depend on it)");
  app.add_option("--seed", o.seed, "frame seed of every measured render (default 1)");
  app.add_option("--threads", o.threads, "threads, as clients of ranks 0..T-1 (default 1)")
      ->check(CLI::Range(1u, 256u));
  app.add_option("--repeat", o.repeat, "render each measured frame N times, keep the least time")
      ->check(CLI::Range(1u, 100u));
  app.add_option("--out", o.out, "output directory (CSV, maps, cached reference)")->required();
  app.add_option("--name", o.name, "scene name in the CSV (default: the scene file's stem)");
  app.add_option("--study", studies,
                 "fixed,adaptive,equal-time,estimate,time-limit,stop-cost,tables (default "
                 "fixed,adaptive,equal-time; tables only rewrites accuracy_time.csv and plots)");
  app.add_option("--fixed-spp", fixed_spp, "spp of the fixed study (default 1,2,4,...,256)");
  app.add_option("--methods", methods,
                 "adaptive methods (default snr,contrast,halfbuffer,interval)");
  app.add_option("--max-spp", max_spp, "maximum spp of the adaptive runs (default 16,64,256)");
  app.add_option("--ci", ci, "confidence levels of snr/contrast/interval (default 0.9999)");
  app.add_option("--stop-range", stop_ranges,
                 "stop ranges the adaptive stop judges at (default: RenderParams's)");
  app.add_option("--equal-time-spp", equal_spp,
                 "max spp of the adaptive runs that get an equal-time fixed render (default: the "
                 "largest --max-spp)");
  app.add_option("--target-error", target_errors,
                 "estimate study: also interval runs at the largest --max-spp stopping at each "
                 "of these RMSE targets (comma-separated)");
  app.add_option("--time-limits", time_limits,
                 "time-limit study: seconds per frame (comma-separated; default 1,3,10)");
  app.add_option("--ray-clock", o.ray_clock,
                 "time-limit study: a client's clock counts its rays traced, R a second, not "
                 "the wall clock (the same frames on any host; compare them at equal rays)")
      ->check(CLI::PositiveNumber);
  app.add_flag("!--no-plot", o.plot, "do not run the plot script");
  app.add_option("--python", o.python, "python interpreter for the plot script");
  app.add_option("--plot-script", o.plot_script, "path of plot_accuracy.py");
  try {
    app.parse(argc, argv);
    o.scene_file = positionals[0];
    if (positionals.size() > 1) o.config = fs::path(positionals[1]);
    if (o.reference_spp % o.reference_passes != 0)
      throw CLI::ValidationError("--reference-spp", "must be a multiple of --reference-passes");
    if (reference.empty() == (o.reference_spp == 0))
      throw CLI::ValidationError("give exactly one of --reference REF.exr and --reference-spp N");
    if (!reference.empty()) o.reference_file = fs::path(reference);
    const auto fits = [](uint32_t w, uint32_t h) { return std::max(w, h) <= kMaxImageSide; };
    if (!size.empty() && !(parse_size(size, o.width, o.height) && fits(o.width, o.height)))
      throw CLI::ValidationError(
          "--size", "'" + size + "' is not WxH, sides 1.." + std::to_string(kMaxImageSide));
    if (!(parse_size(block, o.block_width, o.block_height) && fits(o.block_width, o.block_height)))
      throw CLI::ValidationError(
          "--block", "'" + block + "' is not WxH, sides 1.." + std::to_string(kMaxImageSide));
    if (const auto r = value_named<Roulette>(kRouletteNames, roulette)) {
      o.roulette = *r;
    } else {
      throw CLI::ValidationError("--roulette",
                                 "'" + roulette + "' is not " + name_list<Roulette>(kRouletteNames));
    }
    if (o.name.empty()) o.name = o.scene_file.stem().string();
    if (!studies.empty()) o.studies = parse_list<std::string>(studies);
    for (const std::string& s : o.studies) {
      if (s != "fixed" && s != "adaptive" && s != "equal-time" && s != "stop-cost" &&
          s != "tables" && s != "estimate" && s != "time-limit")
        throw CLI::ValidationError("--study", "unknown study '" + s + "'");
    }
    if (!fixed_spp.empty()) o.fixed_spp = parse_list<uint32_t>(fixed_spp);
    if (!methods.empty()) o.methods = parse_list<std::string>(methods);
    for (const std::string& m : o.methods) {
      const auto method = pilot_method_from_name(m);
      if (!method || *method == PilotMethod::kOff)
        throw CLI::ValidationError("--methods",
                                   "'" + m + "' is not snr, contrast, halfbuffer or interval");
    }
    if (!max_spp.empty()) o.max_spp = parse_list<uint32_t>(max_spp);
    if (!ci.empty()) o.ci = parse_list<double>(ci);
    for (double level : o.ci) {
      if (!(level > 0.0 && level < 1.0)) throw CLI::ValidationError("--ci", "levels are in (0, 1)");
    }
    if (!stop_ranges.empty()) o.stop_ranges = parse_list<float>(stop_ranges);
    for (float r : o.stop_ranges) {
      if (!(r > 0.0f)) throw CLI::ValidationError("--stop-range", "stop ranges are positive");
    }
    if (!equal_spp.empty()) o.equal_time_spp = parse_list<uint32_t>(equal_spp);
    if (!target_errors.empty()) o.target_errors = parse_list<double>(target_errors);
    for (double t : o.target_errors) {
      if (!(t > 0.0 && std::isfinite(t)))
        throw CLI::ValidationError("--target-error", "targets are finite and positive");
    }
    if (!time_limits.empty()) o.time_limits = parse_list<double>(time_limits);
    for (double t : o.time_limits) {
      if (!(t > 0.0 && std::isfinite(t)))
        throw CLI::ValidationError("--time-limits", "limits are finite and positive");
    }
    // The limits a render accepts anywhere else (RENDER, dtracer_server's
    // flags): past them a render would not end, or not fit in memory.
    const auto check_spp = [](const std::vector<uint32_t>& list, const char* flag) {
      for (uint32_t v : list) {
        if (v == 0 || v > kMaxSpp)
          throw CLI::ValidationError(flag, "spp are 1.." + std::to_string(kMaxSpp));
      }
    };
    check_spp(o.fixed_spp, "--fixed-spp");
    check_spp(o.max_spp, "--max-spp");
    check_spp(o.equal_time_spp, "--equal-time-spp");
    if (uint64_t{o.block_width} * o.block_height > kMaxBlockPixels)
      throw CLI::ValidationError(
          "--block", "'" + block + "' exceeds " + std::to_string(kMaxBlockPixels) + " pixels");
  } catch (const CLI::ParseError& error) {
    return app.exit(error);
  }
  try {
    return run(o);
  } catch (const std::exception& error) {
    std::cerr << "dtracer_accuracy: " << error.what() << "\n";
    return 1;
  }
}
