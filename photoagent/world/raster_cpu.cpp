// The CPU rasterizer of photoagent/world/rasterize.py: the EWA projection of the 3D
// Gaussians (project_forward / project_backward), and the same compositing rules
// (alpha clamped to 0.99, contributions under 1/255 skipped, early termination below a
// transmittance of 1e-4), as the forward and backward passes of 3DGS, over 8x8 tiles
// in parallel with OpenMP. Pixel centres are at integer coordinates (OpenCV).
//
// Within a tile, the 8 pixels of a row go through the depth-ordered list together, as
// the threads of a CUDA warp do: the per-pixel arithmetic is written lane-wise without
// branches so the compiler vectorises it, and a Gaussian whose footprint misses the
// whole row is skipped by one scalar test.
#include <torch/extension.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <vector>
#ifdef _OPENMP
#include <omp.h>
#endif

namespace {

constexpr int TILE = 8;
constexpr float ALPHA_MIN = 1.0f / 255.0f;
constexpr float ALPHA_MAX = 0.99f;
constexpr float T_MIN = 1e-4f;
constexpr float LOG_ALPHA_MIN = -5.5413f;  // log(1/255), rounded down

// One visible Gaussian's image-space parameters, in the depth order the tiles list them.
struct Splat {
  int32_t id;
  float mx, my, conic[3], opacity, color[3], z;
  float min_power;  // below this power, alpha is under 1/255 (log(1/255 / opacity))
  float vertex;     // -conic[1] / conic[0]: along a row dy from the centre, the power
                    // peaks at dx = vertex * dy
};

struct Bins {
  std::vector<Splat> splats;     // the visible Gaussians, front to back
  std::vector<int64_t> offsets;  // [tiles + 1]
  std::vector<int32_t> entries;  // per tile, positions in `splats`, front to back
};

inline bool in_view(const float* mean2d, const float* radius, int64_t i, int width,
                    int height) {
  const float r = radius[i], x = mean2d[2 * i], y = mean2d[2 * i + 1];
  return r > 0 && x + r >= 0 && x - r <= width - 1 && y + r >= 0 && y - r <= height - 1;
}

// `ids` sorted by depth, ties in their given order (what std::stable_sort by depth
// gives), by a least-significant-digit radix sort of the depths' bits: four counting
// passes instead of a comparison sort's n log n indirect loads.
void sort_by_depth(std::vector<int32_t>& ids, const float* depth) {
  const size_t m = ids.size();
  if (m < 2) return;
  std::vector<uint32_t> keys(m), keys_tmp(m);
  std::vector<int32_t> ids_tmp(m);
  for (size_t k = 0; k < m; ++k) {
    uint32_t bits;
    const float d = depth[ids[k]] + 0.0f;  // -0 becomes +0: the two compare equal
    std::memcpy(&bits, &d, sizeof(bits));
    // Order-preserving map of IEEE floats to unsigned integers (negatives reversed).
    keys[k] = bits & 0x80000000u ? ~bits : bits | 0x80000000u;
  }
  for (int shift = 0; shift < 32; shift += 8) {
    size_t count[257] = {0};
    for (size_t k = 0; k < m; ++k) ++count[((keys[k] >> shift) & 0xFF) + 1];
    if (count[((keys[0] >> shift) & 0xFF) + 1] == m) continue;  // one digit: no change
    for (int b = 0; b < 256; ++b) count[b + 1] += count[b];
    for (size_t k = 0; k < m; ++k) {
      const size_t at = count[(keys[k] >> shift) & 0xFF]++;
      keys_tmp[at] = keys[k];
      ids_tmp[at] = ids[k];
    }
    keys.swap(keys_tmp);
    ids.swap(ids_tmp);
  }
}

// The Splats of the Gaussians `order` [m], in that order.
std::vector<Splat> make_splats(const int32_t* order, int64_t m, const float* mean2d,
                               const float* conic, const float* opacity, const float* color,
                               const float* depth) {
  std::vector<Splat> splats(m);
#pragma omp parallel for
  for (int64_t k = 0; k < m; ++k) {
    const int32_t g = order[k];
    Splat& s = splats[k];
    s.id = g;
    s.mx = mean2d[2 * g];
    s.my = mean2d[2 * g + 1];
    for (int j = 0; j < 3; ++j) {
      s.conic[j] = conic[3 * g + j];
      s.color[j] = color[3 * g + j];
    }
    s.opacity = opacity[g];
    s.z = depth[g];
    // Less a margin for the rounding of exp_small near the threshold.
    s.min_power = std::log(ALPHA_MIN / std::max(s.opacity, 1e-12f)) - 1e-4f;
    s.vertex = -s.conic[1] / s.conic[0];
  }
  return splats;
}

inline float power_at(const Splat& s, float dx, float dy) {
  const float* c = s.conic;
  return -0.5f * (c[0] * dx * dx + c[2] * dy * dy) - c[1] * dx * dy;
}

// True when the Gaussian stays under alpha 1/255 on the pixels of a tile row, dx from
// dx_first to dx_first + TILE - 1 and dy away from its centre: the power is concave in
// dx, so its largest value there is at the clamped vertex.
inline bool misses_row(const Splat& s, float dx_first, float dy) {
  const float dx = std::clamp(s.vertex * dy, dx_first, dx_first + (TILE - 1));
  return power_at(s, dx, dy) < s.min_power;
}

// True when the Gaussian stays under alpha 1/255 on a whole tile, its pixels dx0..dx0 + 7
// by dy0..dy0 + 7 from its centre: the power is concave, so off the tile's rectangle its
// largest value there is on an edge; each edge's is at its clamped vertex.
inline bool misses_tile(const Splat& s, float dx0, float dy0) {
  const float dx1 = dx0 + (TILE - 1), dy1 = dy0 + (TILE - 1);
  if (dx0 <= 0 && dx1 >= 0 && dy0 <= 0 && dy1 >= 0) return false;  // the centre is inside
  const float across = -s.conic[1] / s.conic[2];  // the vertex along a column
  const float dy_left = std::clamp(across * dx0, dy0, dy1);
  const float dy_right = std::clamp(across * dx1, dy0, dy1);
  return misses_row(s, dx0, dy0) && misses_row(s, dx0, dy1)
         && power_at(s, dx0, dy_left) < s.min_power
         && power_at(s, dx1, dy_right) < s.min_power;
}

// Lists each visible Gaussian, in depth order, in every tile of its 3-sigma box (`radius`)
// where it reaches alpha 1/255: a tile it misses would only add zeros to its pixels, and
// dropping those entries cuts the lists by about a third (low opacities reach 1/255 well
// inside 3 sigma, and an ellipse's box covers tiles off its diagonal). The threads take
// contiguous runs of the depth order, so a tile's entries from thread 0 then thread 1
// are still front to back.
Bins bin_gaussians(const float* mean2d, const float* conic, const float* opacity,
                   const float* color, const float* depth, const float* radius, int64_t n,
                   int width, int height) {
  const int tx = (width + TILE - 1) / TILE, ty = (height + TILE - 1) / TILE;
  const int64_t tiles = static_cast<int64_t>(tx) * ty;
  std::vector<int32_t> order;
  order.reserve(n);
  for (int64_t i = 0; i < n; ++i)
    if (in_view(mean2d, radius, i, width, height)) order.push_back(static_cast<int32_t>(i));
  sort_by_depth(order, depth);
  const int64_t m = static_cast<int64_t>(order.size());
  Bins bins;
  bins.splats = make_splats(order.data(), m, mean2d, conic, opacity, color, depth);
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  // hits[t]: (tile, position) pairs of thread t, in position order; count[t * tiles + j]:
  // how many of them are in tile j.
  std::vector<std::vector<int32_t>> hits(threads);
  std::vector<int64_t> count(static_cast<size_t>(threads) * tiles, 0);
  bins.offsets.assign(tiles + 1, 0);
#pragma omp parallel num_threads(threads)
  {
    int t = 0, team = 1;
#ifdef _OPENMP
    t = omp_get_thread_num();
    team = omp_get_num_threads();
#endif
    std::vector<int32_t>& mine = hits[t];
    int64_t* counted = count.data() + static_cast<size_t>(t) * tiles;
    for (int64_t k = m * t / team; k < m * (t + 1) / team; ++k) {
      const Splat& s = bins.splats[k];
      const float r = radius[s.id];
      const int x0 = std::clamp(static_cast<int>(std::floor((s.mx - r) / TILE)), 0, tx - 1);
      const int x1 = std::clamp(static_cast<int>(std::floor((s.mx + r) / TILE)), 0, tx - 1);
      const int y0 = std::clamp(static_cast<int>(std::floor((s.my - r) / TILE)), 0, ty - 1);
      const int y1 = std::clamp(static_cast<int>(std::floor((s.my + r) / TILE)), 0, ty - 1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          if (misses_tile(s, x * TILE - s.mx, y * TILE - s.my)) continue;
          const int32_t tile = y * tx + x;
          mine.push_back(tile);
          mine.push_back(static_cast<int32_t>(k));
          ++counted[tile];
        }
    }
#pragma omp barrier
#pragma omp single
    {
      // Where each thread's entries of each tile start: tile by tile, thread by thread.
      int64_t total = 0;
      for (int64_t j = 0; j < tiles; ++j) {
        bins.offsets[j] = total;
        for (int u = 0; u < team; ++u) {
          const int64_t c = count[static_cast<size_t>(u) * tiles + j];
          count[static_cast<size_t>(u) * tiles + j] = total;
          total += c;
        }
      }
      bins.offsets[tiles] = total;
      bins.entries.resize(total);
    }  // the implicit barrier of `single`: the starts are in `count`
    for (size_t e = 0; e < mine.size(); e += 2) bins.entries[counted[mine[e]]++] = mine[e + 1];
  }
  return bins;
}

// exp(x) for x in [-10, 0] (callers clamp), to float precision, in plain arithmetic so a
// lane loop that calls it vectorises: 2^n by the exponent bits, times a degree-6
// polynomial of the remainder (Cephes expf).
inline float exp_small(float x) {
  const float n = std::nearbyint(x * 1.44269504f);
  const float r = (x - n * 0.693359375f) + n * 2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const int32_t bits = (static_cast<int32_t>(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return p * scale;
}

// Alpha of a Gaussian at a pixel offset (dx, dy) from its centre; 0 where under 1/255.
// `gval` is the Gaussian's value and `raw` the unclamped opacity * gval.
// The two cut-offs are float selects one after the other, not `&&` of two comparisons:
// GCC turns that `&&` into a mix of boolean widths it can only vectorise with AVX-512
// masks, which left the AVX2 build's lane loops scalar.
inline float lane_alpha(const Splat& s, float dx, float dy, float& gval, float& raw) {
  const float* c = s.conic;
  const float power = std::min(0.0f, -0.5f * (c[0] * dx * dx + c[2] * dy * dy) - c[1] * dx * dy);
  gval = exp_small(std::max(power, -10.0f));
  raw = s.opacity * gval;
  const float a = power >= LOG_ALPHA_MIN ? std::min(ALPHA_MAX, raw) : 0.0f;
  return a >= ALPHA_MIN ? a : 0.0f;
}

// The sum of a lane array's TILE values.
inline float lane_sum(const float* v) {
  float sum = 0.0f;
#pragma omp simd reduction(+ : sum)
  for (int l = 0; l < TILE; ++l) sum += v[l];
  return sum;
}

// The rows of a tile, from (x_start, y_start), where a Gaussian reaches alpha 1/255
// (bit r: row r), the 8 rows' tests at once instead of a branch per row and entry.
inline uint32_t rows_reached(const Splat& s, int x_start, int y_start) {
  const float dx_first = x_start - s.mx;
  uint32_t rows = 0;
#pragma omp simd reduction(| : rows)
  for (int r = 0; r < TILE; ++r)
    rows |= misses_row(s, dx_first, (y_start + r) - s.my) ? 0u : 1u << r;
  return rows;
}

// A tile's Splats, copied next to each other so the row passes read memory in order (the
// buffers are reused from tile to tile), and the rows each reaches.
struct TileList {
  std::vector<Splat> splats;
  std::vector<uint32_t> rows;
};

void gather(const Splat* splats, const int64_t* offsets, const int32_t* entries, int tile,
            int x_start, int y_start, TileList& list) {
  const int64_t begin = offsets[tile], count = offsets[tile + 1] - begin;
  list.splats.resize(count);
  list.rows.resize(count);
  for (int64_t k = 0; k < count; ++k) {
    list.splats[k] = splats[entries[begin + k]];
    list.rows[k] = rows_reached(list.splats[k], x_start, y_start);
  }
}

}  // namespace

// Returns rgb [H, W, 3] (background composited), depth_sum [H, W] (sum of w z),
// alpha [H, W], and for the backward pass: final transmittance [H, W], the number of
// list entries each pixel walked [H, W], the visible Gaussians' ids in depth order [M],
// tile offsets [tiles + 1] and the tiles' entries (positions in that order).
std::vector<torch::Tensor> forward(torch::Tensor mean2d, torch::Tensor conic,
                                   torch::Tensor opacity, torch::Tensor color,
                                   torch::Tensor depth, torch::Tensor radius,
                                   torch::Tensor background, int64_t width, int64_t height) {
  const float* bg = background.data_ptr<float>();
  const Bins bins = bin_gaussians(mean2d.data_ptr<float>(), conic.data_ptr<float>(),
                                  opacity.data_ptr<float>(), color.data_ptr<float>(),
                                  depth.data_ptr<float>(), radius.data_ptr<float>(),
                                  mean2d.size(0), width, height);
  auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  auto i32 = torch::TensorOptions().dtype(torch::kInt32);
  auto rgb = torch::empty({height, width, 3}, f32);
  auto depth_sum = torch::empty({height, width}, f32);
  auto alpha = torch::empty({height, width}, f32);
  auto final_t = torch::empty({height, width}, f32);
  auto walked = torch::empty({height, width}, i32);
  float* out_rgb = rgb.data_ptr<float>();
  float* out_d = depth_sum.data_ptr<float>();
  float* out_a = alpha.data_ptr<float>();
  float* out_t = final_t.data_ptr<float>();
  int32_t* out_n = walked.data_ptr<int32_t>();
  const int tx = (width + TILE - 1) / TILE, ty = (height + TILE - 1) / TILE;
#pragma omp parallel
  {
    TileList list;
    std::vector<int32_t> by_row;  // [row][count]: the entries that reach the row, in order
#pragma omp for schedule(static, 1)
    for (int tile = 0; tile < tx * ty; ++tile) {
      const int x_start = (tile % tx) * TILE, y_start = (tile / tx) * TILE;
      const int lanes = std::min<int>(TILE, width - x_start);
      gather(bins.splats.data(), bins.offsets.data(), bins.entries.data(), tile, x_start,
             y_start, list);
      const int64_t count = static_cast<int64_t>(list.splats.size());
      by_row.resize(TILE * count);
      int64_t reaching[TILE] = {0};
      for (int64_t k = 0; k < count; ++k)
        for (int r = 0; r < TILE; ++r) {  // written always, kept where the row is reached
          by_row[r * count + reaching[r]] = static_cast<int32_t>(k);
          reaching[r] += list.rows[k] >> r & 1;
        }
      for (int y = y_start; y < std::min<int>(y_start + TILE, height); ++y) {
        float T[TILE], cr[TILE], cg[TILE], cb[TILE], d[TILE], open[TILE];
        int32_t stop[TILE];
        for (int l = 0; l < TILE; ++l) {
          T[l] = 1.0f;
          cr[l] = cg[l] = cb[l] = d[l] = 0.0f;
          open[l] = l < lanes ? 1.0f : 0.0f;  // lanes past the image edge start closed
          stop[l] = static_cast<int32_t>(count);
        }
        int still_open = lanes;
        const int32_t* reach = by_row.data() + (y - y_start) * count;
        for (int64_t j = 0; j < reaching[y - y_start] && still_open > 0; ++j) {
          const int32_t k = reach[j];
          const Splat& s = list.splats[k];
          const float dy = y - s.my;
          int closed = 0;
#pragma omp simd reduction(+ : closed)
          for (int l = 0; l < TILE; ++l) {
            float gval, raw;
            const float a = open[l] * lane_alpha(s, x_start + l - s.mx, dy, gval, raw);
            const float next = T[l] * (1.0f - a);
            // Transmittance running out stops the pixel before this Gaussian (a select,
            // not `&&`, for the AVX2 build's sake: see lane_alpha).
            const bool ends = (a > 0.0f ? next : 1.0f) < T_MIN;
            const float w = ends ? 0.0f : a * T[l];
            cr[l] += w * s.color[0];
            cg[l] += w * s.color[1];
            cb[l] += w * s.color[2];
            d[l] += w * s.z;
            T[l] = ends ? T[l] : next;
            stop[l] = ends ? k : stop[l];
            open[l] = ends ? 0.0f : open[l];
            closed += ends ? 1 : 0;
          }
          still_open -= closed;
        }
        for (int l = 0; l < lanes; ++l) {
          const int64_t p = static_cast<int64_t>(y) * width + x_start + l;
          out_rgb[3 * p] = cr[l] + T[l] * bg[0];
          out_rgb[3 * p + 1] = cg[l] + T[l] * bg[1];
          out_rgb[3 * p + 2] = cb[l] + T[l] * bg[2];
          out_d[p] = d[l];
          out_a[p] = 1.0f - T[l];
          out_t[p] = T[l];
          out_n[p] = stop[l];
        }
      }
    }
  }
  const int64_t m = static_cast<int64_t>(bins.splats.size());
  auto order = torch::empty({m}, i32);
  int32_t* order_out = order.data_ptr<int32_t>();
  for (int64_t k = 0; k < m; ++k) order_out[k] = bins.splats[k].id;
  auto offsets = torch::from_blob(const_cast<int64_t*>(bins.offsets.data()),
                                  {static_cast<int64_t>(bins.offsets.size())},
                                  torch::TensorOptions().dtype(torch::kInt64)).clone();
  auto entries = torch::from_blob(const_cast<int32_t*>(bins.entries.data()),
                                  {static_cast<int64_t>(bins.entries.size())}, i32).clone();
  return {rgb, depth_sum, alpha, final_t, walked, order, offsets, entries};
}

// Gradients of mean2d [N, 2], conic [N, 3], opacity [N], color [N, 3], depth [N] and the
// background [3], walking each pixel's contributions back to front (3DGS backward), the
// 8 pixels of a tile row together; a Gaussian's gradient is summed over the tile before
// it is added to the thread's accumulator.
std::vector<torch::Tensor> backward(torch::Tensor mean2d, torch::Tensor conic,
                                    torch::Tensor opacity, torch::Tensor color,
                                    torch::Tensor depth, torch::Tensor background,
                                    torch::Tensor final_t, torch::Tensor walked,
                                    torch::Tensor order, torch::Tensor offsets,
                                    torch::Tensor entries, torch::Tensor grad_rgb,
                                    torch::Tensor grad_depth_sum, torch::Tensor grad_alpha,
                                    int64_t width, int64_t height) {
  const int64_t n = mean2d.size(0), m = order.size(0);
  const std::vector<Splat> visible = make_splats(
      order.data_ptr<int32_t>(), m, mean2d.data_ptr<float>(), conic.data_ptr<float>(),
      opacity.data_ptr<float>(), color.data_ptr<float>(), depth.data_ptr<float>());
  const int64_t* off = offsets.data_ptr<int64_t>();
  const int32_t* ent = entries.data_ptr<int32_t>();
  const float* bg = background.data_ptr<float>();
  const float* tf = final_t.data_ptr<float>();
  const int32_t* nw = walked.data_ptr<int32_t>();
  const float* gr = grad_rgb.data_ptr<float>();
  const float* gd = grad_depth_sum.data_ptr<float>();
  const float* ga = grad_alpha.data_ptr<float>();
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  // Per-thread accumulators of the visible Gaussians (by position in the depth order):
  // 2 mean2d + 3 conic + 1 opacity + 3 color + 1 depth; each thread zeroes its own.
  std::vector<float> acc(static_cast<size_t>(threads) * m * 10);
  std::vector<float> acc_bg(static_cast<size_t>(threads) * 3, 0.0f);
  const int tx = (width + TILE - 1) / TILE, ty = (height + TILE - 1) / TILE;
#pragma omp parallel
  {
    int thread = 0;
#ifdef _OPENMP
    thread = omp_get_thread_num();
#endif
    float* a_out = acc.data() + static_cast<size_t>(thread) * m * 10;
    std::fill(a_out, a_out + m * 10, 0.0f);
    float* bg_out = acc_bg.data() + thread * 3;
    TileList list;
#pragma omp for schedule(static, 1)
    for (int tile = 0; tile < tx * ty; ++tile) {
      const int x_start = (tile % tx) * TILE, y_start = (tile / tx) * TILE;
      const int lanes = std::min<int>(TILE, width - x_start);
      const int rows = std::min<int>(TILE, height - y_start);
      gather(visible.data(), off, ent, tile, x_start, y_start, list);
      // Each row's pixels' state, [row][lane].
      float T[TILE][TILE], T_final[TILE][TILE], g_r[TILE][TILE], g_g[TILE][TILE];
      float g_b[TILE][TILE], g_d[TILE][TILE], g_a[TILE][TILE];
      float behind_r[TILE][TILE], behind_g[TILE][TILE], behind_b[TILE][TILE];
      float behind_d[TILE][TILE];
      int32_t stop[TILE][TILE], last[TILE] = {0};
      int32_t last_of_tile = 0;
      for (int r = 0; r < rows; ++r) {
        for (int l = 0; l < TILE; ++l) {
          const bool inside = l < lanes;
          const int64_t p = static_cast<int64_t>(y_start + r) * width + x_start
                            + (inside ? l : 0);
          T_final[r][l] = T[r][l] = inside ? tf[p] : 1.0f;
          g_r[r][l] = inside ? gr[3 * p] : 0.0f;
          g_g[r][l] = inside ? gr[3 * p + 1] : 0.0f;
          g_b[r][l] = inside ? gr[3 * p + 2] : 0.0f;
          g_d[r][l] = inside ? gd[p] : 0.0f;
          g_a[r][l] = inside ? ga[p] : 0.0f;
          stop[r][l] = inside ? nw[p] : 0;
          last[r] = std::max(last[r], stop[r][l]);
          behind_r[r][l] = T_final[r][l] * bg[0];
          behind_g[r][l] = T_final[r][l] * bg[1];
          behind_b[r][l] = T_final[r][l] * bg[2];
          behind_d[r][l] = 0.0f;
          bg_out[0] += g_r[r][l] * T_final[r][l];
          bg_out[1] += g_g[r][l] * T_final[r][l];
          bg_out[2] += g_b[r][l] * T_final[r][l];
        }
        last_of_tile = std::max(last_of_tile, last[r]);
      }
      // Entry by entry, back to front, through the rows it reaches; its gradients are
      // summed lane-wise over the rows, then over the lanes once: one horizontal sum
      // per entry of the tile rather than per row.
      for (int64_t k = last_of_tile - 1; k >= 0; --k) {
        uint32_t todo = list.rows[k];  // the rows it reaches that walked as far as k
        for (int r = 0; r < TILE; ++r) todo &= k < last[r] ? ~0u : ~(1u << r);
        if (!todo) continue;
        const Splat& s = list.splats[k];
        const float* c = s.conic;
        float v_mx[TILE] = {0}, v_my[TILE] = {0}, v_c0[TILE] = {0}, v_c1[TILE] = {0};
        float v_c2[TILE] = {0}, v_op[TILE] = {0}, v_r[TILE] = {0}, v_g[TILE] = {0};
        float v_b[TILE] = {0}, v_z[TILE] = {0};
        for (; todo; todo &= todo - 1) {
          const int r = __builtin_ctz(todo);
          const float dy = y_start + r - s.my;
#pragma omp simd
          for (int l = 0; l < TILE; ++l) {
            const float dx = x_start + l - s.mx;
            float gval, raw;
            const float hit_alpha = lane_alpha(s, dx, dy, gval, raw);
            const float a = k < stop[r][l] ? hit_alpha : 0.0f;  // behind where it stopped
            const float hit = a > 0.0f ? 1.0f : 0.0f;
            const float inv = 1.0f / (1.0f - a);
            const float T_i = T[r][l] * inv;
            const float w = a * T_i;
            float g_alpha = g_a[r][l] * T_final[r][l] * inv
                            + g_r[r][l] * (T_i * s.color[0] - behind_r[r][l] * inv)
                            + g_g[r][l] * (T_i * s.color[1] - behind_g[r][l] * inv)
                            + g_b[r][l] * (T_i * s.color[2] - behind_b[r][l] * inv)
                            + g_d[r][l] * (T_i * s.z - behind_d[r][l] * inv);
            v_r[l] += g_r[r][l] * w;
            v_g[l] += g_g[r][l] * w;
            v_b[l] += g_b[r][l] * w;
            v_z[l] += g_d[r][l] * w;
            behind_r[r][l] += w * s.color[0];
            behind_g[r][l] += w * s.color[1];
            behind_b[r][l] += w * s.color[2];
            behind_d[r][l] += w * s.z;
            T[r][l] = T_i;
            // A clamped alpha does not move with its inputs.
            g_alpha = raw > ALPHA_MAX ? 0.0f : hit * g_alpha;
            v_op[l] += g_alpha * gval;  // d alpha / d opacity
            const float g_power = g_alpha * raw;  // d alpha / d power = opacity * G
            v_mx[l] += g_power * (c[0] * dx + c[1] * dy);
            v_my[l] += g_power * (c[1] * dx + c[2] * dy);
            v_c0[l] += g_power * (-0.5f * dx * dx);
            v_c1[l] += g_power * (-dx * dy);
            v_c2[l] += g_power * (-0.5f * dy * dy);
          }
        }
        float* out = a_out + 10 * static_cast<int64_t>(ent[off[tile] + k]);
        out[0] += lane_sum(v_mx);
        out[1] += lane_sum(v_my);
        out[2] += lane_sum(v_c0);
        out[3] += lane_sum(v_c1);
        out[4] += lane_sum(v_c2);
        out[5] += lane_sum(v_op);
        out[6] += lane_sum(v_r);
        out[7] += lane_sum(v_g);
        out[8] += lane_sum(v_b);
        out[9] += lane_sum(v_z);
      }
    }
  }
  // The sum over threads, in thread order (deterministic for a thread count), written to
  // each visible Gaussian's rows; the others' gradients stay zero.
  auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  auto g_mean = torch::zeros({n, 2}, f32), g_conic = torch::zeros({n, 3}, f32);
  auto g_op = torch::zeros({n}, f32), g_col = torch::zeros({n, 3}, f32);
  auto g_z = torch::zeros({n}, f32), g_bg = torch::zeros({3}, f32);
  float *pm = g_mean.data_ptr<float>(), *pc = g_conic.data_ptr<float>();
  float *po = g_op.data_ptr<float>(), *pcol = g_col.data_ptr<float>();
  float *pz = g_z.data_ptr<float>(), *pbg = g_bg.data_ptr<float>();
#pragma omp parallel for
  for (int64_t k = 0; k < m; ++k) {
    float v[10] = {0};
    for (int t = 0; t < threads; ++t)
      for (int j = 0; j < 10; ++j) v[j] += acc[(static_cast<size_t>(t) * m + k) * 10 + j];
    const int64_t g = visible[k].id;
    pm[2 * g] = v[0];
    pm[2 * g + 1] = v[1];
    for (int j = 0; j < 3; ++j) pc[3 * g + j] = v[2 + j];
    po[g] = v[5];
    for (int j = 0; j < 3; ++j) pcol[3 * g + j] = v[6 + j];
    pz[g] = v[9];
  }
  for (int t = 0; t < threads; ++t)
    for (int ch = 0; ch < 3; ++ch) pbg[ch] += acc_bg[t * 3 + ch];
  return {g_mean, g_conic, g_op, g_col, g_z, g_bg};
}

namespace {

constexpr float NEAR = 0.01f;

// The camera of an EWA projection: camera-from-world rotation (row-major) and
// translation, pinhole intrinsics, and the bound of the Jacobian's evaluation point
// (x / z and y / z), just outside the image as in 3DGS.
struct Camera {
  float R[9], t[3], fx, fy, cx, cy, lim_x, lim_y;
};

Camera camera_of(torch::Tensor R_cam_world, torch::Tensor t_cam_world, double fx, double fy,
                 double cx, double cy, double lim_x, double lim_y) {
  Camera cam;
  std::memcpy(cam.R, R_cam_world.data_ptr<float>(), sizeof(cam.R));
  std::memcpy(cam.t, t_cam_world.data_ptr<float>(), sizeof(cam.t));
  cam.fx = fx, cam.fy = fy, cam.cx = cx, cam.cy = cy, cam.lim_x = lim_x, cam.lim_y = lim_y;
  return cam;
}

// The rotation [3, 3] (row-major) of a quaternion w, x, y, z of any norm, and that norm.
float rotation_of(const float* quat, float* rot) {
  const float norm = std::sqrt(quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2]
                               + quat[3] * quat[3]);
  const float w = quat[0] / norm, x = quat[1] / norm, y = quat[2] / norm, z = quat[3] / norm;
  const float r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
  std::memcpy(rot, r, sizeof(r));
  return norm;
}

// What the forward and backward of one Gaussian's projection share.
struct Projection {
  float p[3];      // the mean in the camera's frame
  float z_safe;    // p[2], or 1 behind the near plane
  float tx, ty;    // p[0] / z_safe, p[1] / z_safe, clamped to the camera's bounds
  float JW[6];     // [2, 3] the projection's Jacobian J [2, 3] times the camera's rotation
  float M[9];      // [3, 3] rotation times the scales (column j scaled by scale j)
  float rot[9], scale[3], quat_norm;
  float A[6];      // [2, 3] JW M: the 2D covariance is A A^T (+ 0.3 on the diagonal)
  float a, b, c;   // the 2D covariance [[a, b], [b, c]]
  float det;
};

Projection project_one(const Camera& cam, const float* mean, const float* quat,
                       const float* log_scale) {
  Projection q;
  for (int i = 0; i < 3; ++i)
    q.p[i] = cam.R[3 * i] * mean[0] + cam.R[3 * i + 1] * mean[1] + cam.R[3 * i + 2] * mean[2]
             + cam.t[i];
  q.z_safe = q.p[2] > NEAR ? q.p[2] : 1.0f;
  q.tx = std::clamp(q.p[0] / q.z_safe, -cam.lim_x, cam.lim_x);
  q.ty = std::clamp(q.p[1] / q.z_safe, -cam.lim_y, cam.lim_y);
  const float j00 = cam.fx / q.z_safe, j02 = -cam.fx * q.tx / q.z_safe;
  const float j11 = cam.fy / q.z_safe, j12 = -cam.fy * q.ty / q.z_safe;
  for (int k = 0; k < 3; ++k) {
    q.JW[k] = j00 * cam.R[k] + j02 * cam.R[6 + k];
    q.JW[3 + k] = j11 * cam.R[3 + k] + j12 * cam.R[6 + k];
  }
  q.quat_norm = rotation_of(quat, q.rot);
  for (int j = 0; j < 3; ++j) q.scale[j] = std::exp(log_scale[j]);
  for (int i = 0; i < 9; ++i) q.M[i] = q.rot[i] * q.scale[i % 3];
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < 3; ++k)
      q.A[3 * i + k] = q.JW[3 * i] * q.M[k] + q.JW[3 * i + 1] * q.M[3 + k]
                       + q.JW[3 * i + 2] * q.M[6 + k];
  const float* A = q.A;
  q.a = A[0] * A[0] + A[1] * A[1] + A[2] * A[2] + 0.3f;  // the low-pass filter of 3DGS
  q.b = A[0] * A[3] + A[1] * A[4] + A[2] * A[5];
  q.c = A[3] * A[3] + A[4] * A[4] + A[5] * A[5] + 0.3f;
  q.det = q.a * q.c - q.b * q.b;
  return q;
}

}  // namespace

// EWA projection of 3D Gaussians, means [N, 3], quats [N, 4], log_scales [N, 3], into a
// camera (see Camera): as rasterize.py's project_torch, returns mean2d [N, 2], conic
// [N, 3] (the inverse 2D covariance a, b, c of [[a, b], [b, c]]), depth [N] (camera z)
// and radius [N] (3 sigma in pixels, rounded up; 0: behind the near plane or degenerate).
std::vector<torch::Tensor> project_forward(torch::Tensor means, torch::Tensor quats,
                                           torch::Tensor log_scales, torch::Tensor R_cam_world,
                                           torch::Tensor t_cam_world, double fx, double fy,
                                           double cx, double cy, double lim_x, double lim_y) {
  const Camera cam = camera_of(R_cam_world, t_cam_world, fx, fy, cx, cy, lim_x, lim_y);
  const int64_t n = means.size(0);
  auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  auto mean2d = torch::empty({n, 2}, f32), conic = torch::empty({n, 3}, f32);
  auto depth = torch::empty({n}, f32), radius = torch::empty({n}, f32);
  const float *pm = means.data_ptr<float>(), *pq = quats.data_ptr<float>();
  const float* ps = log_scales.data_ptr<float>();
  float *out_m = mean2d.data_ptr<float>(), *out_c = conic.data_ptr<float>();
  float *out_z = depth.data_ptr<float>(), *out_r = radius.data_ptr<float>();
#pragma omp parallel for
  for (int64_t i = 0; i < n; ++i) {
    const Projection q = project_one(cam, pm + 3 * i, pq + 4 * i, ps + 3 * i);
    const float det_safe = q.det > 0 ? q.det : 1.0f;
    out_c[3 * i] = q.c / det_safe;
    out_c[3 * i + 1] = -q.b / det_safe;
    out_c[3 * i + 2] = q.a / det_safe;
    const float mid = 0.5f * (q.a + q.c);
    const float lam = mid + std::sqrt(std::max(mid * mid - q.det, 0.1f));
    out_r[i] = q.p[2] > NEAR && q.det > 0 ? std::ceil(3.0f * std::sqrt(lam)) : 0.0f;
    out_m[2 * i] = cam.fx * q.p[0] / q.z_safe + cam.cx;
    out_m[2 * i + 1] = cam.fy * q.p[1] / q.z_safe + cam.cy;
    out_z[i] = q.p[2];
  }
  return {mean2d, conic, depth, radius};
}

// Gradients of means [N, 3], quats [N, 4] and log_scales [N, 3] from those of
// project_forward's mean2d [N, 2], conic [N, 3] and depth [N] (the chain rule through
// each step of project_one, back to front).
std::vector<torch::Tensor> project_backward(torch::Tensor means, torch::Tensor quats,
                                            torch::Tensor log_scales, torch::Tensor R_cam_world,
                                            torch::Tensor t_cam_world, double fx, double fy,
                                            double cx, double cy, double lim_x, double lim_y,
                                            torch::Tensor grad_mean2d, torch::Tensor grad_conic,
                                            torch::Tensor grad_depth) {
  const Camera cam = camera_of(R_cam_world, t_cam_world, fx, fy, cx, cy, lim_x, lim_y);
  const int64_t n = means.size(0);
  auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  auto g_means = torch::empty({n, 3}, f32), g_quats = torch::empty({n, 4}, f32);
  auto g_scales = torch::empty({n, 3}, f32);
  const float *pm = means.data_ptr<float>(), *pq = quats.data_ptr<float>();
  const float* ps = log_scales.data_ptr<float>();
  const float *gm = grad_mean2d.data_ptr<float>(), *gc = grad_conic.data_ptr<float>();
  const float* gz = grad_depth.data_ptr<float>();
  float *out_m = g_means.data_ptr<float>(), *out_q = g_quats.data_ptr<float>();
  float* out_s = g_scales.data_ptr<float>();
#pragma omp parallel for
  for (int64_t i = 0; i < n; ++i) {
    const Projection q = project_one(cam, pm + 3 * i, pq + 4 * i, ps + 3 * i);
    const float a = q.a, b = q.b, c = q.c, D = q.det;
    const float g0 = gc[3 * i], g1 = gc[3 * i + 1], g2 = gc[3 * i + 2];
    // conic = (c, -b, a) / det, with det = a c - b^2 (or 1 where it is not positive)
    float g_a, g_b, g_c;
    if (D > 0) {
      const float D2 = D * D;
      g_a = (-g0 * c * c + g1 * b * c - g2 * b * b) / D2;
      g_b = (2 * b * c * g0 - g1 * (D + 2 * b * b) + 2 * a * b * g2) / D2;
      g_c = (-g0 * b * b + g1 * a * b - g2 * a * a) / D2;
    } else {
      g_a = g2, g_b = -g1, g_c = g0;
    }
    // [[a, b], [., c]] = A A^T: dL/dA = (G + G^T) A with G = [[g_a, g_b], [0, g_c]]
    const float* A = q.A;
    float g_A[6];
    for (int k = 0; k < 3; ++k) {
      g_A[k] = 2 * g_a * A[k] + g_b * A[3 + k];
      g_A[3 + k] = g_b * A[k] + 2 * g_c * A[3 + k];
    }
    // A = JW M
    float g_M[9], g_JW[6];
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) g_M[3 * r + k] = q.JW[r] * g_A[k] + q.JW[3 + r] * g_A[3 + k];
    for (int r = 0; r < 2; ++r)
      for (int k = 0; k < 3; ++k)
        g_JW[3 * r + k] = g_A[3 * r] * q.M[3 * k] + g_A[3 * r + 1] * q.M[3 * k + 1]
                          + g_A[3 * r + 2] * q.M[3 * k + 2];
    // M = rot diag(scale), scale = exp(log_scale)
    float g_rot[9];
    for (int j = 0; j < 3; ++j) {
      float g_scale = 0;
      for (int r = 0; r < 3; ++r) {
        g_rot[3 * r + j] = g_M[3 * r + j] * q.scale[j];
        g_scale += g_M[3 * r + j] * q.rot[3 * r + j];
      }
      out_s[3 * i + j] = g_scale * q.scale[j];
    }
    // rot of the normalised quaternion, then the normalisation
    const float* quat = pq + 4 * i;
    const float w = quat[0] / q.quat_norm, x = quat[1] / q.quat_norm;
    const float y = quat[2] / q.quat_norm, z = quat[3] / q.quat_norm;
    const float* G = g_rot;
    const float g_unit[4] = {
        2 * (-z * G[1] + y * G[2] + z * G[3] - x * G[5] - y * G[6] + x * G[7]),
        2 * (y * G[1] + z * G[2] + y * G[3] - 2 * x * G[4] - w * G[5] + z * G[6] + w * G[7]
             - 2 * x * G[8]),
        2 * (-2 * y * G[0] + x * G[1] + w * G[2] + x * G[3] + z * G[5] - w * G[6] + z * G[7]
             - 2 * y * G[8]),
        2 * (-2 * z * G[0] - w * G[1] + x * G[2] + w * G[3] - 2 * z * G[4] + y * G[5]
             + x * G[6] + y * G[7])};
    const float unit[4] = {w, x, y, z};
    const float along = unit[0] * g_unit[0] + unit[1] * g_unit[1] + unit[2] * g_unit[2]
                        + unit[3] * g_unit[3];
    for (int k = 0; k < 4; ++k) out_q[4 * i + k] = (g_unit[k] - unit[k] * along) / q.quat_norm;
    // JW = J R: J's non-zero entries j00, j02, j11, j12
    const float g_j00 = g_JW[0] * cam.R[0] + g_JW[1] * cam.R[1] + g_JW[2] * cam.R[2];
    const float g_j02 = g_JW[0] * cam.R[6] + g_JW[1] * cam.R[7] + g_JW[2] * cam.R[8];
    const float g_j11 = g_JW[3] * cam.R[3] + g_JW[4] * cam.R[4] + g_JW[5] * cam.R[5];
    const float g_j12 = g_JW[3] * cam.R[6] + g_JW[4] * cam.R[7] + g_JW[5] * cam.R[8];
    // j00 = fx / zs, j02 = -fx tx / zs, j11 = fy / zs, j12 = -fy ty / zs; mean2d
    const float zs = q.z_safe, zs2 = zs * zs;
    float g_zs = (-cam.fx * g_j00 + cam.fx * q.tx * g_j02 - cam.fy * g_j11
                  + cam.fy * q.ty * g_j12) / zs2;
    float g_tx = -cam.fx * g_j02 / zs, g_ty = -cam.fy * g_j12 / zs;
    // tx = clamp(p0 / zs): no gradient where clamped (torch's clamp passes the bounds)
    const float ux = q.p[0] / zs, uy = q.p[1] / zs;
    g_tx = ux >= -cam.lim_x && ux <= cam.lim_x ? g_tx : 0.0f;
    g_ty = uy >= -cam.lim_y && uy <= cam.lim_y ? g_ty : 0.0f;
    const float g_ux = g_tx + cam.fx * gm[2 * i], g_uy = g_ty + cam.fy * gm[2 * i + 1];
    float g_p[3] = {g_ux / zs, g_uy / zs, gz[i]};
    g_zs -= (g_ux * q.p[0] + g_uy * q.p[1]) / zs2;
    g_p[2] += q.p[2] > NEAR ? g_zs : 0.0f;
    // p = R mean + t
    for (int k = 0; k < 3; ++k)
      out_m[3 * i + k] = cam.R[k] * g_p[0] + cam.R[3 + k] * g_p[1] + cam.R[6 + k] * g_p[2];
  }
  return {g_means, g_quats, g_scales};
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, module) {
  module.def("forward", &forward, "3DGS rasterization, forward");
  module.def("backward", &backward, "3DGS rasterization, backward");
  module.def("project_forward", &project_forward, "EWA projection, forward");
  module.def("project_backward", &project_backward, "EWA projection, backward");
}
