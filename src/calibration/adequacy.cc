#include "suspcal/calibration/adequacy.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "calibration/internal/adequacy_tests.h"
#include "internal/statistics.h"
#include "suspcal/vehicle/fault.h"

namespace suspcal {
namespace {

// For Hann segments at 50 % overlap (docs/spectral_fit.md eq. 11.9): a bin's squared
// residuals correlate with its neighbours' by (4/9)², so the variance of their sum is
// 2 (1 + 2 (4/9)²) = 2.79 times what independent Gaussian residuals would give; a sum
// of auto-spectra over bins has variance (1.944 + 0.166) / K times Σ S² (eq. 12.2).
constexpr double kSquaredResidualVariance = 2.79;
constexpr double kPowerVariance = 2.11;
constexpr double kDecibelsPerLogUnit = 4.3429448190325175;  // 10 / ln 10

// The standard deviation of the mismatch of `reals` residuals from K segments: their
// squares' variance, with Wishart's excess kurtosis 6 / ν for ν = 2K / 1.056 (eq. 12.1).
double MismatchStd(double reals, double segments) {
  return std::sqrt(kSquaredResidualVariance * (1 + 3.17 / segments) / reals);
}

std::string BandText(double low_hz, double high_hz) {
  return fmt::format("{:g}-{:g} Hz", low_hz, high_hz);
}

}  // namespace

bool AdequacyOptions::IsValid(std::string* error) const {
  if (false_rejection > 0 && false_rejection < 1 && mismatch_allowance >= 0 &&
      band_allowance >= 0 && power_allowance_db >= 0 &&
      std::isfinite(mismatch_allowance + band_allowance + power_allowance_db)) {
    return true;
  }
  if (error != nullptr) {
    *error = fmt::format(
        "adequacy: false rejection must be in (0, 1) and the allowances finite and >= 0, "
        "got {:g}, {:g}, {:g}, {:g} dB",
        false_rejection, mismatch_allowance, band_allowance, power_allowance_db);
  }
  return false;
}

namespace internal {

std::vector<std::pair<double, double>> AdequacyBands(double low_hz, double high_hz) {
  std::vector<std::pair<double, double>> bands;
  for (double low = low_hz; low < high_hz; low *= 2) {
    bands.push_back({low, std::min(2 * low, high_hz)});
  }
  if (bands.size() > 1 && bands.back().second < std::sqrt(2.0) * bands.back().first) {
    bands[bands.size() - 2].second = high_hz;
    bands.pop_back();
  }
  return bands;
}

Adequacy SpectralAdequacy(const CrossSpectrum& measured, const SpectralBinFit& fit,
                          const SensorLayout& layout, double band_low_hz,
                          double band_high_hz, const AdequacyOptions& options) {
  const int m = layout.size();
  const int bins = static_cast<int>(measured.frequencies.size());
  const double segments = measured.segments;
  const auto edges = AdequacyBands(band_low_hz, band_high_hz);
  const int tests = 1 + static_cast<int>(edges.size()) * (1 + m);
  const double z =
      internal::UpperNormalQuantile(options.false_rejection / (2.0 * tests));
  Adequacy out;
  out.mismatch = fit.chi2.sum() / fit.expected_chi2.sum();
  out.mismatch_limit =
      1 + z * MismatchStd(static_cast<double>(m) * m * bins, segments) +
      options.mismatch_allowance;
  if (!(out.mismatch <= out.mismatch_limit)) {
    out.findings.push_back(
        {"model_mismatch",
         fmt::format("the model misses the record's spectrum: its misfit is {:.2f} times "
                     "what it should be (at most {:.2f} for a car the model describes)",
                     out.mismatch, out.mismatch_limit)});
  }
  for (const auto& [low, high] : edges) {
    BandAdequacy band;
    band.low_hz = low;
    band.high_hz = high;
    double chi2 = 0, expected = 0, count = 0;
    Eigen::VectorXd power_measured = Eigen::VectorXd::Zero(m);
    Eigen::VectorXd power_model = power_measured, power_square = power_measured;
    for (int k = 0; k < bins; ++k) {
      const double f = measured.frequencies[k];
      if (f < low || (high < band_high_hz ? f >= high : f > high)) continue;
      chi2 += fit.chi2(k);
      expected += fit.expected_chi2(k);
      ++count;
      for (int i = 0; i < m; ++i) {
        power_measured(i) += measured.matrices[k](i, i).real();
        power_model(i) += fit.model_power(k, i);
        power_square(i) += fit.model_power(k, i) * fit.model_power(k, i);
      }
    }
    if (count == 0) continue;
    band.mismatch = chi2 / expected;
    band.mismatch_limit =
        1 + z * MismatchStd(m * m * count, segments) + options.band_allowance;
    if (!(band.mismatch <= band.mismatch_limit)) {
      out.findings.push_back(
          {"band_misfit",
           fmt::format("in {} the model misses the spectrum: misfit {:.2f} times what it "
                       "should be (at most {:.2f})",
                       BandText(low, high), band.mismatch, band.mismatch_limit)});
    }
    double widest = 0;
    for (int i = 0; i < m; ++i) {
      band.power_db.push_back(kDecibelsPerLogUnit *
                              std::log(power_measured(i) / power_model(i)));
      widest = std::max(widest, std::sqrt(kPowerVariance / segments * power_square(i)) /
                                    power_model(i));
    }
    band.power_limit_db = kDecibelsPerLogUnit * z * widest + options.power_allowance_db;
    for (int i = 0; i < m; ++i) {
      if (std::abs(band.power_db[i]) <= band.power_limit_db) continue;
      out.findings.push_back(
          {"channel_misfit",
           fmt::format("channel {}'s power in {} is {:+.1f} dB from the model's (at most "
                       "±{:.1f} dB)",
                       layout.sensors[i].name, BandText(low, high), band.power_db[i],
                       band.power_limit_db)});
    }
    out.bands.push_back(band);
  }
  return out;
}

Adequacy ModalAdequacy(double chi2, int dof, const AdequacyOptions& options) {
  Adequacy out;
  if (dof <= 0) {
    // As many residuals as unknowns: nothing is left to test the model with.
    out.mismatch = std::numeric_limits<double>::quiet_NaN();
    out.mismatch_limit = std::numeric_limits<double>::infinity();
    return out;
  }
  out.mismatch = chi2 / dof;
  out.mismatch_limit = 1 +
                       internal::UpperNormalQuantile(options.false_rejection) *
                           std::sqrt(2.0 / dof) +
                       options.mismatch_allowance;
  if (!(out.mismatch <= out.mismatch_limit)) {
    out.findings.push_back(
        {"model_mismatch",
         fmt::format("the fitted model's modes miss the identified ones: chi² per degree "
                     "of freedom {:.2f} (at most {:.2f} for a car the model describes)",
                     out.mismatch, out.mismatch_limit)});
  }
  return out;
}

void AddValueFindings(CalibrationSummary* summary) {
  Adequacy& adequacy = summary->adequacy;
  if (!adequacy.converged) {
    adequacy.findings.push_back(
        {"not_converged",
         summary->method == "spectral"
             ? fmt::format("the spectral fit did not settle in {} reweightings",
                           summary->reweightings)
             : fmt::format("the fit stopped before converging ({})",
                           summary->termination)});
  }
  for (const ParameterEstimate& p : summary->parameters) {
    if (!p.at_bound || (p.at_lower_bound && IsCornerPartName(p.name))) continue;
    adequacy.findings.push_back(
        {"at_bound", fmt::format("{} is pinned to its {} bound ({:+.0f} % against the "
                                 "vehicle file)",
                                 p.name, p.at_lower_bound ? "lower" : "upper",
                                 100 * (p.value / p.nominal - 1))});
  }
}

}  // namespace internal
}  // namespace suspcal
