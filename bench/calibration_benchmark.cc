// Speed of calibration on the shipped example (problem instance
// reference_sedan_FL_damper_50: 4 channels x 60 000 samples): the fit alone on its
// identified modes, with the default global starts and from the nominal start only; the
// residual with and without its Jacobian; identification plus fit from memory; and the
// spectral fit's parts: the record's cross-spectrum, its residual, the refinement of the
// modal fit, and calibrate's default pipeline from memory.
#include <benchmark/benchmark.h>

#include <vector>

#include "calibration/internal/modal_residual.h"
#include "calibration/internal/spectral_residual.h"
#include "problems/problem_instance.h"
#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/identification/identification.h"
#include "suspcal/simulation/simulated_record.h"

namespace {

using namespace suspcal;

struct Example {
  problems::ProblemInstance instance;
  SensorLayout layout;
  Eigen::MatrixXd record;
  RecordingInfo info;
  IdentificationResult identified;
};

const Example& TheExample() {
  static const Example example = [] {
    Example e;
    e.instance = problems::ReadProblemInstance("reference_sedan_FL_damper_50");
    e.layout = CornerLayout(e.instance.nominal);
    e.record = SimulatedRecord(e.instance.nominal, e.layout, e.instance.simulation);
    e.info.path = "benchmark";
    e.info.channels = e.layout.names();
    e.info.sample_rate_hz = e.instance.simulation.sample_rate_hz;
    e.info.samples = e.record.cols();
    e.identified = IdentifyData(e.record, e.info, CalibrationIdentificationOptions());
    return e;
  }();
  return example;
}

void Fit(benchmark::State& state, int global_runs) {
  const Example& e = TheExample();
  CalibrationOptions options;
  options.global_runs = global_runs;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        Calibrate(e.instance.nominal, e.layout, e.identified.modes, options));
  }
}

void BM_CalibrateFitDefault(benchmark::State& state) {
  Fit(state, CalibrationOptions().global_runs);
}
void BM_CalibrateFitNominalStartOnly(benchmark::State& state) { Fit(state, 0); }

void Residual(benchmark::State& state, bool jacobian) {
  const Example& e = TheExample();
  std::vector<FreeParameter> free;
  for (Corner c : kAllCorners) free.push_back({ParameterKind::kSpringStiffness, c});
  for (Corner c : kAllCorners) free.push_back({ParameterKind::kDamperCoefficient, c});
  std::vector<internal::ModeTarget> targets;
  for (const Mode& m : ComputeModes(e.instance.truth, e.layout)) {
    if (IsBodyMode(m.label)) {
      targets.push_back(
          {m.label, m.frequency_hz, 0.01, m.damping_ratio, 0.01, m.shape, 0.05});
    }
  }
  const internal::ModalResidual residual(e.instance.nominal, e.layout, free, targets);
  std::vector<double> theta(free.size(), 0.0), r(residual.num_residuals()),
      j(residual.num_residuals() * free.size());
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        residual.Compute(theta.data(), r.data(), jacobian ? j.data() : nullptr));
  }
}

void BM_ModalResidual(benchmark::State& state) { Residual(state, false); }
void BM_ModalResidualWithJacobian(benchmark::State& state) { Residual(state, true); }

void BM_IdentifyAndCalibrate(benchmark::State& state) {
  const Example& e = TheExample();
  for (auto _ : state) {
    const IdentificationResult id =
        IdentifyData(e.record, e.info, CalibrationIdentificationOptions());
    benchmark::DoNotOptimize(
        Calibrate(e.instance.nominal, e.layout, id.modes, CalibrationOptions()));
  }
}

CrossSpectrum SpectrumOf(const Example& e) {
  return RecordSpectrum(e.record, e.info.sample_rate_hz, SpectralCalibrationOptions());
}

void BM_CrossSpectrum(benchmark::State& state) {
  const Example& e = TheExample();
  for (auto _ : state) benchmark::DoNotOptimize(SpectrumOf(e));
}

void SpectralResidualCost(benchmark::State& state, bool jacobian) {
  const Example& e = TheExample();
  const internal::SpectralResidual residual(e.instance.nominal, e.layout, RoadOptions(),
                                            SpectrumOf(e));
  std::vector<double> theta = residual.NominalStart();
  std::vector<double> r(residual.num_residuals()),
      j(residual.num_residuals() * theta.size());
  const double* parameters[] = {theta.data()};
  double* jacobians[] = {j.data()};
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        residual.Evaluate(parameters, r.data(), jacobian ? jacobians : nullptr));
  }
}
void BM_SpectralResidual(benchmark::State& state) { SpectralResidualCost(state, false); }
void BM_SpectralResidualWithJacobian(benchmark::State& state) {
  SpectralResidualCost(state, true);
}

// Eq. 11.9: the information and the score's covariance at the start.
void BM_SpectralInformation(benchmark::State& state) {
  const Example& e = TheExample();
  const internal::SpectralResidual residual(e.instance.nominal, e.layout, RoadOptions(),
                                            SpectrumOf(e));
  const std::vector<double> theta = residual.NominalStart();
  internal::SpectralResidual::Information information;
  for (auto _ : state) {
    benchmark::DoNotOptimize(residual.InformationAt(theta.data(), &information));
  }
}

void BM_RefineBySpectrum(benchmark::State& state) {
  const Example& e = TheExample();
  const CrossSpectrum spectrum = SpectrumOf(e);
  const CalibrationSummary modal =
      Calibrate(e.instance.nominal, e.layout, e.identified.modes, CalibrationOptions());
  for (auto _ : state) {
    benchmark::DoNotOptimize(RefineBySpectrum(modal, e.instance.nominal, spectrum,
                                              RoadOptions(),
                                              SpectralCalibrationOptions()));
  }
}

void BM_IdentifyAndCalibrateSpectral(benchmark::State& state) {
  const Example& e = TheExample();
  for (auto _ : state) {
    const IdentificationResult id =
        IdentifyData(e.record, e.info, CalibrationIdentificationOptions());
    benchmark::DoNotOptimize(CalibrateModalThenSpectral(
        e.instance.nominal, e.layout, id.modes, SpectrumOf(e), RoadOptions(),
        CalibrationOptions(), SpectralCalibrationOptions()));
  }
}

BENCHMARK(BM_CalibrateFitDefault)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_CalibrateFitNominalStartOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ModalResidual)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ModalResidualWithJacobian)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IdentifyAndCalibrate)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_CrossSpectrum)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpectralResidual)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpectralResidualWithJacobian)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpectralInformation)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RefineBySpectrum)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_IdentifyAndCalibrateSpectral)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
