// Speed of identification on 4 channels x 60 000 samples (10 minutes at 100 Hz) of the
// reference sedan: SSI-cov at i = 60 with all orders to 120, stabilisation and selection,
// with and without uncertainty; and the `identify` pipeline: the default (one band, then
// the maximum-likelihood refinement of the body modes), SSI alone, and SSI split in two
// at 5 Hz.
#include <benchmark/benchmark.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
#include <vector>

#include "identification/internal/ssi_core.h"
#include "suspcal/identification/identification.h"
#include "suspcal/identification/ssi.h"
#include "suspcal/recording/correlation.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/simulation/simulation.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

const Eigen::MatrixXd& Record() {
  static const Eigen::MatrixXd data = [] {
    const suspcal::Vehicle v = suspcal::ReadVehicle("reference");
    suspcal::SimulationOptions options;
    options.noise_snr_db = 30;
    return suspcal::SimulatedRecord(v, suspcal::CornerLayout(v), options);
  }();
  return data;
}

void SsiCov(benchmark::State& state, bool uncertainty) {
  const Eigen::MatrixXd& y = Record();
  suspcal::SsiOptions options;
  options.block_rows = 60;
  options.max_order = 120;
  options.min_order = 2;
  options.uncertainty = uncertainty;
  for (auto _ : state) {
    const suspcal::Correlations c =
        suspcal::ComputeCorrelations(y, 100, 119, uncertainty ? 50 : 1);
    benchmark::DoNotOptimize(suspcal::IdentifyModes(c, options));
  }
}

void BM_SsiCovOrdersTo120(benchmark::State& state) { SsiCov(state, false); }

// The stages of BM_SsiCovOrdersTo120, each alone: the 120 lag correlations (both
// cores); the Toeplitz matrix and its decomposition (240 x 240; the Gram matrix on both
// cores, the eigenproblem on one); on one core, the eigenvalues
// of the system matrices of orders 2-120 with the shapes of the poles in the default
// band and damping limits, as the SSI takes them (it spreads the orders over the
// cores), and without the shapes; as a baseline the full eigen-decompositions (values
// and all vectors).
void BM_StageCorrelations(benchmark::State& state) {
  for (auto _ : state)
    benchmark::DoNotOptimize(suspcal::ComputeCorrelations(Record(), 100, 119, 1));
}

// The correlations of the same record by each way of summing them (eq. 2.2; 1 the
// matrix products, 2 the FFTs, 0 the choice of their cost model), to a largest lag of
// 29-239, in one block and in the 50 blocks of the uncertainty, on both cores.
void BM_Correlations(benchmark::State& state) {
  const auto method = static_cast<suspcal::CorrelationMethod>(state.range(0));
  const int max_lag = static_cast<int>(state.range(1));
  const int blocks = static_cast<int>(state.range(2));
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        suspcal::ComputeCorrelations(Record(), 100, max_lag, blocks, method));
  }
}

const suspcal::Correlations& Lags() {
  static const suspcal::Correlations c =
      suspcal::ComputeCorrelations(Record(), 100, 119, 1);
  return c;
}

void BM_StageToeplitzSvd(benchmark::State& state) {
  for (auto _ : state) {
    const auto m = suspcal::internal::BuildSubspaceMatrix(
        Lags(), suspcal::SsiMethod::kCovariance, 60);
    benchmark::DoNotOptimize(suspcal::internal::DecomposeSubspace(m.h));
  }
}

const std::vector<suspcal::internal::SystemMatrices>& SystemsOfAllOrders() {
  static const std::vector<suspcal::internal::SystemMatrices> all = [] {
    const auto m = suspcal::internal::BuildSubspaceMatrix(
        Lags(), suspcal::SsiMethod::kCovariance, 60);
    const suspcal::internal::MultiOrderSystems systems(
        suspcal::internal::DecomposeSubspace(m.h), 4, 120);
    std::vector<suspcal::internal::SystemMatrices> out;
    for (int n = 2; n <= 120; n += 2) out.push_back(systems.At(n));
    return out;
  }();
  return all;
}

void EigenAllOrders(benchmark::State& state, bool shapes) {
  const suspcal::SsiOptions limits;
  for (auto _ : state) {
    for (const auto& system : SystemsOfAllOrders()) {
      const suspcal::internal::SystemEigenSolver eig(system);
      if (!shapes) {
        benchmark::DoNotOptimize(eig.eigenvalues().data());
        continue;
      }
      for (Eigen::Index k = 0; k < eig.eigenvalues().size(); ++k) {
        const std::complex<double> mu = eig.eigenvalues()(k);
        if (!(mu.imag() > 0)) continue;
        const std::complex<double> lambda = suspcal::internal::ContinuousPole(mu, 100);
        const double f = std::abs(lambda) / (2 * M_PI),
                     zeta = -lambda.real() / std::abs(lambda);
        if (f >= limits.band_low_hz && f <= limits.band_high_hz &&
            zeta >= limits.min_damping && zeta <= limits.max_damping)
          benchmark::DoNotOptimize(eig.Shape(k));
      }
    }
  }
}

void BM_StageEigenAllOrders(benchmark::State& state) { EigenAllOrders(state, true); }
// The same without the shapes: the Hessenberg forms and their eigenvalues alone
// (double-shift QR on the active block, eq. 3.9).
void BM_StageEigenvaluesAllOrders(benchmark::State& state) {
  EigenAllOrders(state, false);
}

// As a baseline for eq. 3.9, the same Hessenberg forms and Eigen's real Schur forms
// (which keep the whole quasi-triangular matrix, without Schur vectors).
void BM_StageEigenvaluesAllOrdersRealSchur(benchmark::State& state) {
  for (auto _ : state) {
    for (const auto& system : SystemsOfAllOrders()) {
      const Eigen::HessenbergDecomposition<Eigen::MatrixXd> hessenberg(system.a);
      Eigen::RealSchur<Eigen::MatrixXd> schur;
      schur.computeFromHessenberg(hessenberg.matrixH(), Eigen::MatrixXd(), false);
      benchmark::DoNotOptimize(schur.matrixT().data());
    }
  }
}

void BM_StageEigenAllOrdersFullDecomposition(benchmark::State& state) {
  for (auto _ : state) {
    for (const auto& system : SystemsOfAllOrders()) {
      Eigen::EigenSolver<Eigen::MatrixXd> eig(system.a);
      const Eigen::MatrixXcd vectors = eig.eigenvectors();
      benchmark::DoNotOptimize(vectors.data());
    }
  }
}
void BM_SsiCovOrdersTo120WithUncertainty(benchmark::State& state) { SsiCov(state, true); }

void Identify(benchmark::State& state, double split_hz, bool refine,
              bool refine_hops = true) {
  const Eigen::MatrixXd& y = Record();
  suspcal::RecordingInfo info;
  info.path = "benchmark";
  info.channels = {"FL", "FR", "RL", "RR"};
  info.sample_rate_hz = 100;
  info.samples = y.cols();
  suspcal::IdentificationOptions options;
  options.split_hz = split_hz;
  options.refine = refine;
  options.refine_hops = refine_hops;
  for (auto _ : state) {
    benchmark::DoNotOptimize(suspcal::IdentifyData(y, info, options));
  }
}

// The default: SSI, then the maximum-likelihood refinements of the body modes and of the
// hops; and without the hops'.
void BM_IdentifyDefault(benchmark::State& state) { Identify(state, 0.0, true); }
void BM_IdentifyBodyRefinementOnly(benchmark::State& state) {
  Identify(state, 0.0, true, false);
}
void BM_IdentifySsiOnly(benchmark::State& state) { Identify(state, 0.0, false); }
void BM_IdentifySplitAt5Hz(benchmark::State& state) { Identify(state, 5.0, false); }

BENCHMARK(BM_SsiCovOrdersTo120)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_SsiCovOrdersTo120WithUncertainty)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_StageCorrelations)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Correlations)
    ->ArgNames({"method", "max_lag", "blocks"})
    ->ArgsProduct({{0, 1, 2}, {29, 59, 119, 239}, {1, 50}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(0.5);
BENCHMARK(BM_StageToeplitzSvd)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_StageEigenAllOrders)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_StageEigenvaluesAllOrders)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_StageEigenvaluesAllOrdersRealSchur)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_StageEigenAllOrdersFullDecomposition)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_IdentifyDefault)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_IdentifyBodyRefinementOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_IdentifySsiOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_IdentifySplitAt5Hz)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
