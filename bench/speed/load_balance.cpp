// dtracer_load_balance SCENE.3ds CONFIG [W H] [--algorithm rt|pt] [--spp N]:
// measures every block's render cost on one single-threaded client, then
// simulates the farm for N = 1..64 clients under three assignments and
// prints the balance mean / max of the per-client cost (1 = perfect):
//   mod     block b to client b mod N (the thesis; the farm's time-limited frames)
//   strips  contiguous runs of blocks, one per client
//   dynamic a work queue: each block to the client that is free first (the
//           farm's frames without a time limit)
#include <algorithm>
#include <chrono>
#include <iostream>
#include <numeric>
#include <queue>
#include <string>

#include "core/loader/scene_loader.h"
#include "core/render/render.h"

namespace dtracer {
namespace {

double balance(const std::vector<double>& per_client) {
  const double total = std::accumulate(per_client.begin(), per_client.end(), 0.0);
  const double worst = *std::max_element(per_client.begin(), per_client.end());
  return total / per_client.size() / worst;
}

double mod_balance(const std::vector<double>& cost, size_t n) {
  std::vector<double> load(n, 0.0);
  for (size_t b = 0; b < cost.size(); ++b) load[b % n] += cost[b];
  return balance(load);
}

double strips_balance(const std::vector<double>& cost, size_t n) {
  std::vector<double> load(n, 0.0);
  for (size_t b = 0; b < cost.size(); ++b) load[b * n / cost.size()] += cost[b];
  return balance(load);
}

double dynamic_balance(const std::vector<double>& cost, size_t n) {
  using Slot = std::pair<double, size_t>;  // busy until, client
  std::priority_queue<Slot, std::vector<Slot>, std::greater<>> free_at;
  for (size_t c = 0; c < n; ++c) free_at.push({0.0, c});
  std::vector<double> load(n, 0.0);
  for (double c : cost) {
    auto [t, client] = free_at.top();
    free_at.pop();
    load[client] += c;
    free_at.push({t + c, client});
  }
  return balance(load);
}

int run(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: dtracer_load_balance SCENE.3ds CONFIG [W H] [pt SPP]\n";
    return 2;
  }
  const std::filesystem::path config = argv[2];
  LoadReport report;
  const Scene scene = load_scene(argv[1], &config, report);
  RenderParams p;
  p.width = argc > 4 ? std::stoul(argv[3]) : 640;
  p.height = argc > 4 ? std::stoul(argv[4]) : 480;
  if (argc > 6) {
    p.algorithm = Algorithm::kPathTracing;
    p.spp = std::stoul(argv[6]);
  }
  p.camera = initial_camera(scene, p.width, p.height);
  EmbreeDevice device;
  const TraceScene trace(device, scene);
  const BlockGrid grid = block_grid(p);
  // Each block timed on its own: the cost the balance schemes share out, not
  // a client's frame (that is client/session's loop over its assigned blocks).
  std::vector<double> cost;
  for (uint32_t b = 0; b < grid.block_count(); ++b) {
    const auto start = std::chrono::steady_clock::now();
    render_block(scene, trace, grid.block(b), p);
    cost.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::cout << "# " << argv[1] << " " << p.width << "x" << p.height << ", " << grid.block_count()
            << " blocks of " << p.block_width << "x" << p.block_height << ", "
            << (p.algorithm == Algorithm::kPathTracing ? "pt " + std::to_string(p.spp) + " spp"
                                                       : std::string("rt"))
            << ", frame cost " << std::accumulate(cost.begin(), cost.end(), 0.0) << " s\n"
            << "| N | mod | strips | dynamic |\n| ---: | ---: | ---: | ---: |\n";
  for (size_t n : {1, 2, 4, 8, 16, 32, 48, 64}) {
    std::cout << "| " << n << " | " << mod_balance(cost, n) << " | " << strips_balance(cost, n)
              << " | " << dynamic_balance(cost, n) << " |\n";
  }
  return 0;
}

}  // namespace
}  // namespace dtracer

int main(int argc, char** argv) {
  try {
    return dtracer::run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "dtracer_load_balance: " << error.what() << "\n";
    return 1;
  }
}
