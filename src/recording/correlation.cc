#include "suspcal/recording/correlation.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <complex>
#include <thread>
#include <unsupported/Eigen/FFT>

#include "internal/parallel.h"
#include "suspcal/error.h"

namespace suspcal {
namespace {

// Below this many products a run is summed on one core: starting threads would cost
// more than they save.
constexpr double kParallelProducts = 1 << 16;

// The cross-spectra of the pieces of one wave of a run's FFTs, complex entries (4 MB).
constexpr Eigen::Index kWaveSpectra = 1 << 18;

// Of the products y_s y_{s-k}' for s = t .. t + run - 1, how many reach before the
// record's start (s - k < 0): they are not counted, and the direct sums skip them.
Eigen::Index SkippedAtStart(int k, std::int64_t t, Eigen::Index run) {
  return std::clamp<std::int64_t>(k - t, 0, run);
}

// How a run is cut for the FFTs (eq. 2.2): pieces of L - K samples, L a power of two
// (the FFT's fastest lengths) chosen for the least transform work, pieces x L log2 L.
struct FftPlan {
  Eigen::Index length = 0;  // L
  Eigen::Index step = 0;    // L - K: the samples of a piece
  Eigen::Index pieces = 0;
  double work = INFINITY;  // pieces x L log2 L
};

FftPlan PlanFft(int max_lag, Eigen::Index run) {
  FftPlan best;
  // The first length whose single piece holds the run ends the search.
  for (Eigen::Index length = 8;; length *= 2) {
    if (length <= max_lag) continue;
    FftPlan plan;
    plan.length = length;
    plan.step = length - max_lag;
    plan.pieces = (run + plan.step - 1) / plan.step;
    plan.work = static_cast<double>(plan.pieces * length) * std::log2(length);
    if (plan.work < best.work) best = plan;
    if (plan.step >= run) break;
  }
  return best;
}

// Whether the FFTs are predicted faster for a run than the matrix products. The costs
// are fitted to `identification_benchmark --benchmark_filter=BM_Correlations` on 4
// channels (docs/identification.md §2): 0.15 ns a multiply-add of the products, 0.96 ns
// a unit L log2 L of one real transform, 1.74 ns a sample of a pair's conjugate product
// and lags. A run takes 2l forward transforms a piece and l² inverse ones.
bool FftIsFaster(int channels, int max_lag, Eigen::Index run) {
  const double l = channels, lags = max_lag + 1;
  const FftPlan plan = PlanFft(max_lag, run);
  const double length = static_cast<double>(plan.length);
  const double direct = 0.15 * l * l * lags * static_cast<double>(run);
  const double transforms = 2 * l * plan.work + l * l * length * std::log2(length);
  const double products = l * l * (static_cast<double>(plan.pieces) * length + lags);
  return 0.96 * transforms + 1.74 * products < direct;
}

}  // namespace

// Per worker an FFT object (it caches its plans and twiddles), a padded signal or a
// pair's lags, and the half spectra of the piece's channels (0..l-1) and of their lagged
// windows (l..2l-1); and the cross-spectra of each piece of a wave, to be added in the
// order of the pieces whatever the number of cores.
struct CorrelationAccumulator::FftWork {
  explicit FftWork(int workers, int channels)
      : fft(workers),
        buffer(workers),
        spectra(workers, std::vector<std::vector<std::complex<double>>>(2 * channels)) {
    for (auto& f : fft) f.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  }
  std::vector<Eigen::FFT<double>> fft;
  std::vector<std::vector<double>> buffer;
  std::vector<std::vector<std::vector<std::complex<double>>>> spectra;
  std::vector<Eigen::MatrixXcd> piece_spectra;  // (L/2 + 1) x l², column a + l b
};

Eigen::MatrixXd Correlations::Sum(int lag) const {
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(channels, channels);
  for (const auto& block : block_sums) sum += block[lag];
  return sum;
}

Eigen::MatrixXd Correlations::Lag(int lag) const {
  return Sum(lag) / static_cast<double>(samples - lag);
}

Eigen::MatrixXd Correlations::BlockLag(int block, int lag) const {
  return block_sums[block][lag] / static_cast<double>(block_counts[block][lag]);
}

Correlations Correlations::Weighted(const Eigen::VectorXd& weight) const {
  assert(weight.size() == channels);
  Correlations out = *this;
  for (auto& block : out.block_sums) {
    for (Eigen::MatrixXd& sum : block) sum = weight.asDiagonal() * sum * weight.asDiagonal();
  }
  out.head = weight.asDiagonal() * head;
  out.tail = weight.asDiagonal() * tail;
  return out;
}

CorrelationAccumulator::CorrelationAccumulator(int channels, int max_lag,
                                               std::int64_t total_samples, int num_blocks,
                                               CorrelationMethod method)
    : method_(method) {
  if (channels < 1 || max_lag < 1 || num_blocks < 1 ||
      total_samples < static_cast<std::int64_t>(num_blocks) * (max_lag + 1)) {
    ThrowBadInput(
        "correlations need at least one channel, a lag >= 1 and more than "
        "max_lag samples in each block");
  }
  c_.channels = channels;
  c_.max_lag = max_lag;
  c_.samples = total_samples;
  c_.block_sums.assign(num_blocks,
                       std::vector<Eigen::MatrixXd>(
                           max_lag + 1, Eigen::MatrixXd::Zero(channels, channels)));
  c_.block_counts.assign(num_blocks, std::vector<std::int64_t>(max_lag + 1, 0));
  c_.head.setZero(channels, max_lag + 1);
  c_.tail.setZero(channels, max_lag + 1);
  history_.setZero(channels, max_lag);
}

CorrelationAccumulator::CorrelationAccumulator(CorrelationAccumulator&&) noexcept =
    default;
CorrelationAccumulator& CorrelationAccumulator::operator=(
    CorrelationAccumulator&&) noexcept = default;
CorrelationAccumulator::~CorrelationAccumulator() = default;

void CorrelationAccumulator::AddRunDirect(int block, std::int64_t t, Eigen::Index j,
                                          Eigen::Index run) {
  const int lag_max = c_.max_lag;
  auto add_lag = [&](int k) {
    const Eigen::Index skip = SkippedAtStart(k, t, run);
    const Eigen::Index len = run - skip;
    if (len == 0) return;
    const Eigen::Index later = lag_max + j + skip;
    c_.block_sums[block][k].noalias() +=
        work_.middleCols(later, len) * work_.middleCols(later - k, len).transpose();
  };
  // Each lag's sum is written by one thread, in the same order as serially, so the
  // result does not depend on the number of cores.
  if (static_cast<double>(run) * (lag_max + 1) >= kParallelProducts) {
    internal::ParallelFor(lag_max + 1, add_lag);
  } else {
    for (int k = 0; k <= lag_max; ++k) add_lag(k);
  }
}

// Eq. 2.2: with x_a the piece of channel a zero-padded to L and w_b the piece of
// channel b with the K = max_lag samples before it, sum_s x_a(s) w_b(s + K - k) is the
// entry (a, b) of lag k, read at K - k from the inverse transform of conj(X_a) W_b.
// L >= piece + K keeps the circular correlation free of wrap-around; the samples before
// the record's start are zeros in the history, so they add nothing.
void CorrelationAccumulator::AddRunFft(int block, Eigen::Index j, Eigen::Index run) {
  const int l = c_.channels, lag_max = c_.max_lag;
  const FftPlan plan = PlanFft(lag_max, run);
  if (!fft_) {
    fft_ = std::make_unique<FftWork>(
        std::max(1, static_cast<int>(std::thread::hardware_concurrency())), l);
  }
  FftWork& f = *fft_;
  const Eigen::Index bins = plan.length / 2 + 1;
  // The cross-spectra conj(X_a) W_b of one piece, into slot `slot` of its wave.
  auto piece = [&](int w, Eigen::Index p, Eigen::Index slot) {
    const Eigen::Index first = j + p * plan.step;  // work_ column of its window
    const Eigen::Index count = std::min(plan.step, run - p * plan.step);
    std::vector<double>& x = f.buffer[w];
    for (int q = 0; q < 2 * l; ++q) {
      const bool window = q >= l;
      const int channel = window ? q - l : q;
      const Eigen::Index from = window ? first : first + lag_max;
      const Eigen::Index n = window ? count + lag_max : count;
      x.assign(plan.length, 0.0);
      for (Eigen::Index s = 0; s < n; ++s) x[s] = work_(channel, from + s);
      f.fft[w].fwd(f.spectra[w][q], x);
    }
    Eigen::MatrixXcd& products = f.piece_spectra[slot];
    for (int b = 0; b < l; ++b) {
      for (int a = 0; a < l; ++a) {
        const auto &xa = f.spectra[w][a], &wb = f.spectra[w][l + b];
        for (Eigen::Index i = 0; i < bins; ++i)
          products(i, a + l * b) = std::conj(xa[i]) * wb[i];
      }
    }
  };
  const bool parallel = static_cast<double>(run) * (lag_max + 1) >= kParallelProducts;
  const int cores = parallel ? static_cast<int>(f.fft.size()) : 1;
  // The transforms are linear: the pieces' cross-spectra are summed, in the order of the
  // pieces, and each pair's lags come from one inverse transform a run (eq. 2.2), in
  // waves of at most kWaveSpectra complex entries so that memory does not grow with the
  // run (a wave each starts the threads anew).
  const Eigen::Index wave =
      std::clamp<Eigen::Index>(kWaveSpectra / (bins * l * l), 1, plan.pieces);
  f.piece_spectra.resize(wave);
  for (Eigen::MatrixXcd& m : f.piece_spectra) m.resize(bins, l * l);
  Eigen::MatrixXcd total = Eigen::MatrixXcd::Zero(bins, l * l);
  for (Eigen::Index start = 0; start < plan.pieces; start += wave) {
    const Eigen::Index size = std::min(wave, plan.pieces - start);
    const int workers = static_cast<int>(std::min<Eigen::Index>(cores, size));
    internal::ParallelFor(workers, [&](int w) {
      for (Eigen::Index slot = w; slot < size; slot += workers)
        piece(w, start + slot, slot);
    });
    for (Eigen::Index slot = 0; slot < size; ++slot) total += f.piece_spectra[slot];
  }
  const int workers = std::min(cores, l * l);
  internal::ParallelFor(workers, [&](int w) {
    std::vector<double>& x = f.buffer[w];
    std::vector<std::complex<double>> spectrum(bins);
    for (int pair = w; pair < l * l; pair += workers) {
      for (Eigen::Index i = 0; i < bins; ++i) spectrum[i] = total(i, pair);
      f.fft[w].inv(x, spectrum, plan.length);
      for (int k = 0; k <= lag_max; ++k)
        c_.block_sums[block][k](pair % l, pair / l) += x[lag_max - k];
    }
  });
}

void CorrelationAccumulator::Add(const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
  assert(chunk.rows() == c_.channels);
  const int lag_max = c_.max_lag;
  const Eigen::Index m = chunk.cols();
  if (seen_ + m > c_.samples) ThrowBadInput("more samples than announced");
  // work = [history | chunk]: column lag_max + j is sample seen_ + j.
  work_.resize(c_.channels, lag_max + m);
  work_.leftCols(lag_max) = history_;
  work_.rightCols(m) = chunk;
  const int nb = c_.num_blocks();
  Eigen::Index j = 0;
  while (j < m) {
    // The run of this chunk's samples that fall in one block.
    const std::int64_t t = seen_ + j;
    const int block = static_cast<int>(t * nb / c_.samples);
    const std::int64_t block_end = ((block + 1) * c_.samples + nb - 1) / nb;
    const Eigen::Index run = std::min<Eigen::Index>(m - j, block_end - t);
    const bool fft =
        method_ == CorrelationMethod::kFft ||
        (method_ == CorrelationMethod::kAuto && FftIsFaster(c_.channels, lag_max, run));
    if (fft) {
      AddRunFft(block, j, run);
    } else {
      AddRunDirect(block, t, j, run);
    }
    for (int k = 0; k <= lag_max; ++k)
      c_.block_counts[block][k] += run - SkippedAtStart(k, t, run);
    j += run;
  }
  // Keep the first and last max_lag + 1 samples and the history for the next chunk.
  for (Eigen::Index col = 0; col < m && seen_ + col <= lag_max; ++col) {
    c_.head.col(seen_ + col) = chunk.col(col);
  }
  for (Eigen::Index col = std::max<Eigen::Index>(0, m - (lag_max + 1)); col < m; ++col) {
    const std::int64_t back = c_.samples - 1 - (seen_ + col);  // 0 = last sample
    if (back <= lag_max) c_.tail.col(lag_max - back) = chunk.col(col);
  }
  history_ = work_.rightCols(lag_max);
  seen_ += m;
}

Correlations CorrelationAccumulator::Finish(double sample_rate_hz) {
  if (seen_ != c_.samples) ThrowBadInput("fewer samples than announced");
  c_.sample_rate_hz = sample_rate_hz;
  return c_;
}

Correlations ComputeCorrelations(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                 double sample_rate_hz, int max_lag, int num_blocks,
                                 CorrelationMethod method) {
  CorrelationAccumulator accumulator(static_cast<int>(data.rows()), max_lag, data.cols(),
                                     num_blocks, method);
  constexpr Eigen::Index kChunk = 8192;
  for (Eigen::Index at = 0; at < data.cols(); at += kChunk) {
    accumulator.Add(data.middleCols(at, std::min(kChunk, data.cols() - at)));
  }
  return accumulator.Finish(sample_rate_hz);
}

}  // namespace suspcal
