// The CPU rasterizer of photoagent/world/rasterize.py: the same compositing rules
// (alpha clamped to 0.99, contributions under 1/255 skipped, early termination below a
// transmittance of 1e-4), as the forward and backward passes of 3DGS, over 8x8 tiles
// in parallel with OpenMP. Pixel centres are at integer coordinates (OpenCV).
#include <torch/extension.h>

#include <algorithm>
#include <cmath>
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

struct Bins {
  std::vector<int64_t> offsets;  // [tiles + 1]
  std::vector<int32_t> ids;      // gaussian ids, per tile, front to back
};

Bins bin_gaussians(const float* mean2d, const float* radius, const float* depth, int64_t n,
                   int width, int height) {
  const int tx = (width + TILE - 1) / TILE, ty = (height + TILE - 1) / TILE;
  std::vector<int32_t> order;
  order.reserve(n);
  for (int64_t i = 0; i < n; ++i) {
    const float r = radius[i], x = mean2d[2 * i], y = mean2d[2 * i + 1];
    if (r > 0 && x + r >= 0 && x - r <= width - 1 && y + r >= 0 && y - r <= height - 1)
      order.push_back(static_cast<int32_t>(i));
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](int32_t a, int32_t b) { return depth[a] < depth[b]; });
  std::vector<int64_t> counts(static_cast<size_t>(tx) * ty + 1, 0);
  auto range = [&](int32_t i, int& x0, int& x1, int& y0, int& y1) {
    const float r = radius[i], x = mean2d[2 * i], y = mean2d[2 * i + 1];
    x0 = std::clamp(static_cast<int>(std::floor((x - r) / TILE)), 0, tx - 1);
    x1 = std::clamp(static_cast<int>(std::floor((x + r) / TILE)), 0, tx - 1);
    y0 = std::clamp(static_cast<int>(std::floor((y - r) / TILE)), 0, ty - 1);
    y1 = std::clamp(static_cast<int>(std::floor((y + r) / TILE)), 0, ty - 1);
  };
  for (int32_t i : order) {
    int x0, x1, y0, y1;
    range(i, x0, x1, y0, y1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) ++counts[static_cast<size_t>(y) * tx + x + 1];
  }
  Bins bins;
  bins.offsets.resize(counts.size());
  std::partial_sum(counts.begin(), counts.end(), bins.offsets.begin());
  bins.ids.resize(bins.offsets.back());
  std::vector<int64_t> fill(bins.offsets.begin(), bins.offsets.end() - 1);
  for (int32_t i : order) {
    int x0, x1, y0, y1;
    range(i, x0, x1, y0, y1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) bins.ids[fill[static_cast<size_t>(y) * tx + x]++] = i;
  }
  return bins;
}

// One Gaussian's image-space parameters, copied next to the others of its tile so the
// pixel loops read memory in order.
struct Splat {
  int32_t id;
  float mx, my, conic[3], opacity, color[3], z;
};

std::vector<Splat> gather(const int32_t* ids, int64_t count, const float* mean2d,
                          const float* conic, const float* opacity, const float* color,
                          const float* depth) {
  std::vector<Splat> splats(count);
  for (int64_t k = 0; k < count; ++k) {
    const int32_t g = ids[k];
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
  }
  return splats;
}

inline float splat_alpha(const Splat& s, float px, float py, float& dx, float& dy,
                         float& gval, float& raw) {
  dx = px - s.mx;
  dy = py - s.my;
  const float* c = s.conic;
  const float power = std::min(0.0f, -0.5f * (c[0] * dx * dx + c[2] * dy * dy) - c[1] * dx * dy);
  if (power < LOG_ALPHA_MIN) return 0.0f;  // below 1/255 whatever the opacity: skip the exp
  gval = std::exp(power);
  raw = s.opacity * gval;
  return std::min(ALPHA_MAX, raw);
}

}  // namespace

// Returns rgb [H, W, 3] (background composited), depth_sum [H, W] (sum of w z),
// alpha [H, W], and for the backward pass: final transmittance [H, W], the number of
// list entries each pixel walked [H, W], tile offsets and the binned ids.
std::vector<torch::Tensor> forward(torch::Tensor mean2d, torch::Tensor conic,
                                   torch::Tensor opacity, torch::Tensor color,
                                   torch::Tensor depth, torch::Tensor radius,
                                   torch::Tensor background, int64_t width, int64_t height) {
  const int64_t n = mean2d.size(0);
  const float* m = mean2d.data_ptr<float>();
  const float* co = conic.data_ptr<float>();
  const float* op = opacity.data_ptr<float>();
  const float* col = color.data_ptr<float>();
  const float* z = depth.data_ptr<float>();
  const float* bg = background.data_ptr<float>();
  Bins bins = bin_gaussians(m, radius.data_ptr<float>(), z, n, width, height);
  auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  auto rgb = torch::empty({height, width, 3}, f32);
  auto depth_sum = torch::empty({height, width}, f32);
  auto alpha = torch::empty({height, width}, f32);
  auto final_t = torch::empty({height, width}, f32);
  auto walked = torch::empty({height, width}, torch::TensorOptions().dtype(torch::kInt32));
  float* out_rgb = rgb.data_ptr<float>();
  float* out_d = depth_sum.data_ptr<float>();
  float* out_a = alpha.data_ptr<float>();
  float* out_t = final_t.data_ptr<float>();
  int32_t* out_n = walked.data_ptr<int32_t>();
  const int tx = (width + TILE - 1) / TILE, ty = (height + TILE - 1) / TILE;
#pragma omp parallel for schedule(static, 1)
  for (int tile = 0; tile < tx * ty; ++tile) {
    const int64_t begin = bins.offsets[tile], end = bins.offsets[tile + 1];
    const int x_start = (tile % tx) * TILE, y_start = (tile / tx) * TILE;
    std::vector<Splat> splats = gather(bins.ids.data() + begin, end - begin, m, co, op, col, z);
    const int64_t count = end - begin;
    for (int y = y_start; y < std::min<int>(y_start + TILE, height); ++y) {
      for (int x = x_start; x < std::min<int>(x_start + TILE, width); ++x) {
        float T = 1.0f, c[3] = {0, 0, 0}, d = 0.0f;
        int64_t k = 0;
        for (; k < count; ++k) {
          const Splat& s = splats[k];
          float dx, dy, gval, raw;
          const float a = splat_alpha(s, x, y, dx, dy, gval, raw);
          if (a < ALPHA_MIN) continue;
          const float next = T * (1.0f - a);
          if (next < T_MIN) break;
          const float w = a * T;
          for (int ch = 0; ch < 3; ++ch) c[ch] += w * s.color[ch];
          d += w * s.z;
          T = next;
        }
        const int64_t p = static_cast<int64_t>(y) * width + x;
        for (int ch = 0; ch < 3; ++ch) out_rgb[3 * p + ch] = c[ch] + T * bg[ch];
        out_d[p] = d;
        out_a[p] = 1.0f - T;
        out_t[p] = T;
        out_n[p] = static_cast<int32_t>(k);
      }
    }
  }
  auto offsets = torch::from_blob(bins.offsets.data(), {static_cast<int64_t>(bins.offsets.size())},
                                  torch::TensorOptions().dtype(torch::kInt64)).clone();
  auto ids = torch::from_blob(bins.ids.data(), {static_cast<int64_t>(bins.ids.size())},
                              torch::TensorOptions().dtype(torch::kInt32)).clone();
  return {rgb, depth_sum, alpha, final_t, walked, offsets, ids};
}

// Gradients of mean2d [N, 2], conic [N, 3], opacity [N], color [N, 3], depth [N] and the
// background [3], walking each pixel's contributions back to front (3DGS backward).
std::vector<torch::Tensor> backward(torch::Tensor mean2d, torch::Tensor conic,
                                    torch::Tensor opacity, torch::Tensor color,
                                    torch::Tensor depth, torch::Tensor background,
                                    torch::Tensor final_t, torch::Tensor walked,
                                    torch::Tensor offsets, torch::Tensor ids,
                                    torch::Tensor grad_rgb, torch::Tensor grad_depth_sum,
                                    torch::Tensor grad_alpha, int64_t width, int64_t height) {
  const int64_t n = mean2d.size(0);
  const float* m = mean2d.data_ptr<float>();
  const float* co = conic.data_ptr<float>();
  const float* op = opacity.data_ptr<float>();
  const float* col = color.data_ptr<float>();
  const float* z = depth.data_ptr<float>();
  const float* bg = background.data_ptr<float>();
  const float* tf = final_t.data_ptr<float>();
  const int32_t* nw = walked.data_ptr<int32_t>();
  const int64_t* off = offsets.data_ptr<int64_t>();
  const int32_t* id = ids.data_ptr<int32_t>();
  const float* gr = grad_rgb.data_ptr<float>();
  const float* gd = grad_depth_sum.data_ptr<float>();
  const float* ga = grad_alpha.data_ptr<float>();
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  // Per-thread accumulators: 2 mean2d + 3 conic + 1 opacity + 3 color + 1 depth.
  std::vector<float> acc(static_cast<size_t>(threads) * n * 10, 0.0f);
  std::vector<float> acc_bg(static_cast<size_t>(threads) * 3, 0.0f);
  const int tx = (width + TILE - 1) / TILE, ty = (height + TILE - 1) / TILE;
#pragma omp parallel for schedule(static, 1)
  for (int tile = 0; tile < tx * ty; ++tile) {
    int thread = 0;
#ifdef _OPENMP
    thread = omp_get_thread_num();
#endif
    float* a_out = acc.data() + static_cast<size_t>(thread) * n * 10;
    float* bg_out = acc_bg.data() + thread * 3;
    const int64_t begin = off[tile];
    const int x_start = (tile % tx) * TILE, y_start = (tile / tx) * TILE;
    std::vector<Splat> splats = gather(id + begin, off[tile + 1] - begin, m, co, op, col, z);
    for (int y = y_start; y < std::min<int>(y_start + TILE, height); ++y) {
      for (int x = x_start; x < std::min<int>(x_start + TILE, width); ++x) {
        const int64_t p = static_cast<int64_t>(y) * width + x;
        const float T_final = tf[p];
        const float g_rgb[3] = {gr[3 * p], gr[3 * p + 1], gr[3 * p + 2]};
        const float g_d = gd[p], g_a = ga[p];
        for (int ch = 0; ch < 3; ++ch) bg_out[ch] += g_rgb[ch] * T_final;
        float T = T_final;
        float behind_c[3] = {T_final * bg[0], T_final * bg[1], T_final * bg[2]};
        float behind_d = 0.0f;
        for (int64_t k = nw[p] - 1; k >= 0; --k) {
          const Splat& s = splats[k];
          const int32_t g = s.id;
          float dx, dy, gval, raw;
          const float a = splat_alpha(s, x, y, dx, dy, gval, raw);
          if (a < ALPHA_MIN) continue;
          const float one_minus = 1.0f - a;
          const float T_i = T / one_minus;
          const float w = a * T_i;
          float g_alpha = g_a * T_final / one_minus;
          for (int ch = 0; ch < 3; ++ch) {
            const float c = s.color[ch];
            g_alpha += g_rgb[ch] * (T_i * c - behind_c[ch] / one_minus);
            a_out[10 * g + 6 + ch] += g_rgb[ch] * w;
            behind_c[ch] += w * c;
          }
          g_alpha += g_d * (T_i * s.z - behind_d / one_minus);
          a_out[10 * g + 9] += g_d * w;
          behind_d += w * s.z;
          T = T_i;
          if (raw > ALPHA_MAX) continue;  // clamped: alpha does not move with its inputs
          a_out[10 * g + 5] += g_alpha * gval;  // d alpha / d opacity
          const float g_power = g_alpha * raw;  // d alpha / d power = opacity * G
          const float* c = s.conic;
          a_out[10 * g + 0] += g_power * (c[0] * dx + c[1] * dy);
          a_out[10 * g + 1] += g_power * (c[1] * dx + c[2] * dy);
          a_out[10 * g + 2] += g_power * (-0.5f * dx * dx);
          a_out[10 * g + 3] += g_power * (-dx * dy);
          a_out[10 * g + 4] += g_power * (-0.5f * dy * dy);
        }
      }
    }
  }
  auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  auto g_mean = torch::zeros({n, 2}, f32), g_conic = torch::zeros({n, 3}, f32);
  auto g_op = torch::zeros({n}, f32), g_col = torch::zeros({n, 3}, f32);
  auto g_z = torch::zeros({n}, f32), g_bg = torch::zeros({3}, f32);
  float *pm = g_mean.data_ptr<float>(), *pc = g_conic.data_ptr<float>();
  float *po = g_op.data_ptr<float>(), *pcol = g_col.data_ptr<float>();
  float *pz = g_z.data_ptr<float>(), *pbg = g_bg.data_ptr<float>();
  for (int t = 0; t < threads; ++t) {
    const float* a_in = acc.data() + static_cast<size_t>(t) * n * 10;
#pragma omp parallel for
    for (int64_t g = 0; g < n; ++g) {
      const float* v = a_in + 10 * g;
      pm[2 * g] += v[0];
      pm[2 * g + 1] += v[1];
      for (int j = 0; j < 3; ++j) pc[3 * g + j] += v[2 + j];
      po[g] += v[5];
      for (int j = 0; j < 3; ++j) pcol[3 * g + j] += v[6 + j];
      pz[g] += v[9];
    }
    for (int ch = 0; ch < 3; ++ch) pbg[ch] += acc_bg[t * 3 + ch];
  }
  return {g_mean, g_conic, g_op, g_col, g_z, g_bg};
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, module) {
  module.def("forward", &forward, "3DGS rasterization, forward");
  module.def("backward", &backward, "3DGS rasterization, backward");
}
