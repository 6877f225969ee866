// The SSIM loss of photoagent/world/ssim.py on the CPU: mean SSIM of two [H, W, 3]
// images with an 11x11 Gaussian window (sigma 1.5), zero padded as the torch version's
// F.conv2d(padding=5) is, forward and backward, over image rows in parallel with OpenMP.
//
// The images stay [H, W, 3]: a row is one array of n = 3W floats, and the horizontal
// blur of a channel is then a 1D blur of that array with the taps 3 apart, whose zero
// padding is 15 floats each side (a tap outside the row is a pixel outside the image).
// The blur's input is copied into a zero-bordered image (5 rows above and below, the
// rows rounded up to whole blocks of 8 lanes), so every tap loop runs over full blocks
// with no test at the edges. Each output row blurs vertically first into a padded row
// buffer, then horizontally, so no blurred image is ever stored: the separable blur is
// the same sum in another order, equal to float rounding.
//
// The tap loops are written lane-wise, 8 floats of a row together with the taps outside
// (as in raster_cpu.cpp): the compiler then keeps each block's sums in vector registers
// across the 11 taps, where a loop over a whole row per tap would load and store them.
#include <torch/extension.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace {

constexpr int TAPS = 11, HALF = 5;
constexpr int LANES = 8;
constexpr int PAD = 3 * HALF;  // floats of zero padding each side of a row buffer
constexpr float C1 = 0.01f * 0.01f, C2 = 0.03f * 0.03f;

// The normalised 1D Gaussian window, as the torch version builds it.
std::array<float, TAPS> window() {
  std::array<double, TAPS> g;
  double sum = 0.0;
  for (int k = 0; k < TAPS; ++k) sum += g[k] = std::exp(-(k - HALF) * (k - HALF) / (2 * 1.5 * 1.5));
  std::array<float, TAPS> w;
  for (int k = 0; k < TAPS; ++k) w[k] = static_cast<float>(g[k] / sum);
  return w;
}

// Row length n rounded up to whole blocks of lanes.
int64_t padded_length(int64_t n) { return (n + LANES - 1) / LANES * LANES; }

// Zeros in the 5 rows above and below the image in `bordered` [H + 10, stride].
void zero_border_rows(torch::Tensor& bordered, int height) {
  bordered.narrow(0, 0, HALF).zero_();
  bordered.narrow(0, HALF + height, HALF).zero_();
}

// An image [H + 10, stride] holding image [H, n] in rows 5 .. H + 4, columns 0 .. n-1,
// and zeros around it: the vertical blur's input, every tap of every block inside it.
torch::Tensor zero_bordered(const float* image, int height, int64_t n, int64_t stride) {
  auto out = torch::empty({height + 2 * HALF, stride},
                          torch::TensorOptions().dtype(torch::kFloat32));
  zero_border_rows(out, height);
  float* o = out.data_ptr<float>();
  // One thread: a copy runs at memory speed, and a parallel region of its own would be one
  // more wait for every thread.
  for (int r = 0; r < height; ++r) {
    float* tail = std::copy(image + r * n, image + (r + 1) * n, o + (r + HALF) * stride);
    std::fill(tail, tail + (stride - n), 0.0f);
  }
  return out;
}

// Row buffers for one thread: `count` rows of `stride` floats, zero padded by PAD floats
// each side for the horizontal blur; row(q) points at the first float inside.
struct RowBuffers {
  RowBuffers(int count, int64_t stride)
      : stride(stride), data(count * (stride + 2 * PAD), 0.0f) {}
  float* row(int q) { return data.data() + q * (stride + 2 * PAD) + PAD; }
  int64_t stride;
  std::vector<float> data;
};

// Three arrays blurred alike into `out` [3][stride]: out[c][i] = sum over the taps k of
// g[k] * in[c][i + k * step], by blocks of lanes (the backward's vertical pass, step one
// bordered row, and its horizontal one, step 3 from the padding's start).
inline void blur3(const float* const in[3], int64_t step, const std::array<float, TAPS>& g,
                  float* const out[3], int64_t stride) {
  for (int64_t i0 = 0; i0 < stride; i0 += LANES) {
    float s0[LANES] = {}, s1[LANES] = {}, s2[LANES] = {};
    for (int k = 0; k < TAPS; ++k) {
      const int64_t t = i0 + k * step;
#pragma omp simd
      for (int l = 0; l < LANES; ++l) {
        s0[l] += g[k] * in[0][t + l];
        s1[l] += g[k] * in[1][t + l];
        s2[l] += g[k] * in[2][t + l];
      }
    }
    for (int l = 0; l < LANES; ++l) {
      out[0][i0 + l] = s0[l];
      out[1][i0 + l] = s1[l];
      out[2][i0 + l] = s2[l];
    }
  }
}

void check_image(const torch::Tensor& t, const char* name) {
  TORCH_CHECK(t.device().is_cpu() && t.scalar_type() == torch::kFloat32 && t.is_contiguous()
                  && t.dim() == 3 && t.size(2) == 3,
              name, " must be a contiguous float32 CPU tensor [H, W, 3]");
}

}  // namespace

// a, b [H, W, 3]. Returns the mean SSIM (a 0-d tensor) and, for the backward pass, the
// partial derivatives of each pixel's SSIM with respect to its window's mean of a, mean
// of a*a and mean of a*b, each zero bordered as the blur's input is ([H + 10, stride],
// stride = 3W rounded up to 8).
std::vector<torch::Tensor> forward(torch::Tensor a, torch::Tensor b) {
  check_image(a, "a");
  check_image(b, "b");
  TORCH_CHECK(a.sizes() == b.sizes(), "a and b must have the same shape");
  const int height = static_cast<int>(a.size(0));
  const int64_t n = a.size(1) * 3, stride = padded_length(n);
  const auto xs = zero_bordered(a.data_ptr<float>(), height, n, stride);
  const auto ys = zero_bordered(b.data_ptr<float>(), height, n, stride);
  const float* x = xs.data_ptr<float>();
  const float* y = ys.data_ptr<float>();
  auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  // Forward writes every column of the image's rows, so only the border rows need zeros.
  auto d_mu = torch::empty({height + 2 * HALF, stride}, f32);
  auto d_xx = torch::empty_like(d_mu), d_xy = torch::empty_like(d_mu);
  for (auto* d : {&d_mu, &d_xx, &d_xy}) zero_border_rows(*d, height);
  float* o_mu = d_mu.data_ptr<float>();
  float* o_xx = d_xx.data_ptr<float>();
  float* o_xy = d_xy.data_ptr<float>();
  const std::array<float, TAPS> g = window();
  double total = 0.0;
#pragma omp parallel reduction(+ : total)
  {
    // Vertically blurred x, y, x*x, y*y and x*y of one row.
    RowBuffers v(5, stride);
    float *v_x = v.row(0), *v_y = v.row(1), *v_xx = v.row(2), *v_yy = v.row(3),
          *v_xy = v.row(4);
#pragma omp for schedule(static)
    for (int r = 0; r < height; ++r) {
      for (int64_t i0 = 0; i0 < stride; i0 += LANES) {
        float s_x[LANES] = {}, s_y[LANES] = {}, s_xx[LANES] = {}, s_yy[LANES] = {},
              s_xy[LANES] = {};
        for (int k = 0; k < TAPS; ++k) {  // input row r + k - 5 is bordered row r + k
          const float* p = x + (r + k) * stride + i0;
          const float* q = y + (r + k) * stride + i0;
#pragma omp simd
          for (int l = 0; l < LANES; ++l) {
            s_x[l] += g[k] * p[l];
            s_y[l] += g[k] * q[l];
            s_xx[l] += g[k] * (p[l] * p[l]);
            s_yy[l] += g[k] * (q[l] * q[l]);
            s_xy[l] += g[k] * (p[l] * q[l]);
          }
        }
        for (int l = 0; l < LANES; ++l) {
          v_x[i0 + l] = s_x[l];
          v_y[i0 + l] = s_y[l];
          v_xx[i0 + l] = s_xx[l];
          v_yy[i0 + l] = s_yy[l];
          v_xy[i0 + l] = s_xy[l];
        }
      }
      const int64_t base = (r + HALF) * stride;
      float row_sum = 0.0f;
      for (int64_t i0 = 0; i0 < stride; i0 += LANES) {
        float mx[LANES] = {}, my[LANES] = {}, exx[LANES] = {}, eyy[LANES] = {},
              exy[LANES] = {};
        for (int j = 0; j < TAPS; ++j) {
          const int64_t t = i0 + 3 * (j - HALF);
#pragma omp simd
          for (int l = 0; l < LANES; ++l) {
            mx[l] += g[j] * v_x[t + l];
            my[l] += g[j] * v_y[t + l];
            exx[l] += g[j] * v_xx[t + l];
            eyy[l] += g[j] * v_yy[t + l];
            exy[l] += g[j] * v_xy[t + l];
          }
        }
#pragma omp simd reduction(+ : row_sum)
        for (int l = 0; l < LANES; ++l) {
          // S = A1 A2 / (B1 B2) with A1 = 2 mx my + c1, A2 = 2 cov + c2,
          // B1 = mx^2 + my^2 + c1, B2 = var_x + var_y + c2; cov = exy - mx my and
          // var_x = exx - mx^2 make mx enter A2 and B2 too.
          const float var_x = exx[l] - mx[l] * mx[l], var_y = eyy[l] - my[l] * my[l];
          const float cov = exy[l] - mx[l] * my[l];
          const float a1 = 2 * mx[l] * my[l] + C1, a2 = 2 * cov + C2;
          const float b1 = mx[l] * mx[l] + my[l] * my[l] + C1, b2 = var_x + var_y + C2;
          const float inv = 1.0f / (b1 * b2);
          const float s = a1 * a2 * inv;
          // Lanes past the row's end are outside the image: no SSIM, and zeros in the
          // partial derivatives' border, where the backward blur reads them.
          const bool inside = i0 + l < n;
          row_sum += inside ? s : 0.0f;
          const float ds_dmu = (2 * my[l] * (a2 - a1) - 2 * mx[l] * s * (b2 - b1)) * inv;
          o_mu[base + i0 + l] = inside ? ds_dmu : 0.0f;
          o_xx[base + i0 + l] = inside ? -s / b2 : 0.0f;
          o_xy[base + i0 + l] = inside ? 2 * a1 * inv : 0.0f;
        }
      }
      total += row_sum;
    }
  }
  const double mean = total / (static_cast<double>(height) * n);
  return {torch::tensor(static_cast<float>(mean)), d_mu, d_xx, d_xy};
}

// The gradient of the mean SSIM with respect to a [H, W, 3], times grad (the gradient of
// the loss with respect to the mean SSIM), from forward's partial derivatives: the blur
// is linear and its transpose is the same zero-padded blur (the window is symmetric), so
// dL/da = grad / N * (blur(d_mu) + 2 a blur(d_xx) + b blur(d_xy)), N = 3 H W.
torch::Tensor backward(torch::Tensor a, torch::Tensor b, torch::Tensor d_mu,
                       torch::Tensor d_xx, torch::Tensor d_xy, double grad) {
  check_image(a, "a");
  check_image(b, "b");
  const int height = static_cast<int>(a.size(0));
  const int64_t n = a.size(1) * 3, stride = padded_length(n);
  TORCH_CHECK(d_mu.size(0) == height + 2 * HALF && d_mu.size(1) == stride,
              "the partial derivatives must come from forward on images of a's shape");
  const float* x = a.data_ptr<float>();
  const float* y = b.data_ptr<float>();
  const float* p_mu = d_mu.data_ptr<float>();
  const float* p_xx = d_xx.data_ptr<float>();
  const float* p_xy = d_xy.data_ptr<float>();
  auto grad_a = torch::empty_like(a);
  float* out = grad_a.data_ptr<float>();
  const float scale = static_cast<float>(grad / (static_cast<double>(height) * n));
  const std::array<float, TAPS> g = window();
#pragma omp parallel
  {
    // Rows 0-2: the partial derivatives blurred vertically; 3-5: then horizontally.
    RowBuffers v(6, stride);
    float* vertical[3] = {v.row(0), v.row(1), v.row(2)};
    float* both[3] = {v.row(3), v.row(4), v.row(5)};
    float *h_mu = both[0], *h_xx = both[1], *h_xy = both[2];
#pragma omp for schedule(static)
    for (int r = 0; r < height; ++r) {
      // bordered row r + k is input row r + k - 5; a row buffer's taps are 3 floats apart
      const float* rows[3] = {p_mu + r * stride, p_xx + r * stride, p_xy + r * stride};
      blur3(rows, stride, g, vertical, stride);
      const float* taps[3] = {vertical[0] - PAD, vertical[1] - PAD, vertical[2] - PAD};
      blur3(taps, 3, g, both, stride);
      const int64_t base = static_cast<int64_t>(r) * n;
#pragma omp simd
      for (int64_t i = 0; i < n; ++i)
        out[base + i] = scale * (h_mu[i] + 2 * x[base + i] * h_xx[i] + y[base + i] * h_xy[i]);
    }
  }
  return grad_a;
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, module) {
  module.def("forward", &forward, "mean SSIM of two [H, W, 3] images, forward");
  module.def("backward", &backward, "mean SSIM of two [H, W, 3] images, backward");
}
