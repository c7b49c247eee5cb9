// The wheel hops that identify's default pipeline (SSI and both refinements, the
// vehicle's modes as the second start) finds and labels on standing records seen by
// four body and four wheel-hub accelerometers (docs/results/sensor_sets.md): 10 minutes
// at 100 Hz, white road, 30 dB, both shipped vehicles, healthy and with a 25 % loss of
// the FL damper. Per case: the records with all four hops labelled, and per hop the
// runs it was labelled in, the RMS of its frequency's and damping's errors (% of the
// truth) and of the errors over their sigmas. Prints Markdown tables.
// Usage: wheel_hops [seeds=20] [hop band's end, Hz = identify's default]
#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "internal/statistics.h"
#include "suspcal/error.h"
#include "suspcal/identification/identification.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

constexpr ModeLabel kHops[] = {ModeLabel::kHopFL, ModeLabel::kHopFR, ModeLabel::kHopRL,
                               ModeLabel::kHopRR};

struct HopErrors {
  std::vector<double> frequency, damping, frequency_z, damping_z;  // %, and / sigma
};

struct Case {
  int records = 0, all_four = 0;
  HopErrors hops[4];
};

Case Study(const Vehicle& vehicle, const std::vector<Fault>& faults, int seeds,
           double hop_band_high_hz) {
  const SensorLayout layout = CornerAndWheelLayout(vehicle);
  const std::vector<Mode> truth = ComputeModes(ApplyFaults(vehicle, faults), layout);
  Case out;
  for (int k = 0; k < seeds; ++k) {
    SimulationOptions simulation;
    simulation.duration_s = 600;
    simulation.noise_snr_db = 30;
    simulation.seed = 2000 + k;
    simulation.faults = faults;
    const Eigen::MatrixXd y = SimulatedRecord(vehicle, layout, simulation);
    IdentificationOptions options;
    options.model = IdentificationOptions::Model{vehicle, layout};
    if (hop_band_high_hz > 0) options.wheel_hop_band_high_hz = hop_band_high_hz;
    ++out.records;
    try {
      IdentificationResult r =
          IdentifyData(y, SimulatedRecordInfo(layout, simulation, y), options);
      LabelModes(vehicle, layout, &r);
      int found = 0;
      for (int h = 0; h < 4; ++h) {
        const Mode& t = truth[static_cast<int>(kHops[h])];
        for (size_t m = 0; m < r.modes.size(); ++m) {
          if (r.labels[m] != ModeLabelName(kHops[h])) continue;
          const IdentifiedMode& mode = r.modes[m];
          const double df = mode.frequency_hz - t.frequency_hz;
          const double dz = mode.damping_ratio - t.damping_ratio;
          out.hops[h].frequency.push_back(100 * df / t.frequency_hz);
          out.hops[h].damping.push_back(100 * dz / t.damping_ratio);
          out.hops[h].frequency_z.push_back(df / mode.frequency_std);
          out.hops[h].damping_z.push_back(dz / mode.damping_ratio_std);
          ++found;
          break;
        }
      }
      out.all_four += found == 4;
    } catch (const Error&) {
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 20;
  const double hop_band_high_hz = argc > 2 ? std::atof(argv[2]) : 0;
  for (const char* name : {"reference_sedan", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    for (const std::vector<Fault>& faults :
         {std::vector<Fault>{}, std::vector<Fault>{{Corner::kFL, Part::kDamper, 0.25}}}) {
      const Case c = Study(vehicle, faults, seeds, hop_band_high_hz);
      fmt::print("\n### {}, {}: all four hops labelled in {} of {} records\n\n", name,
                 faults.empty() ? "healthy" : FaultToString(faults[0]), c.all_four,
                 c.records);
      fmt::print("| hop | labelled | f error RMS | f error/σ RMS | ζ error RMS | ζ error/σ RMS |\n"
                 "|---|---|---|---|---|---|\n");
      for (int h = 0; h < 4; ++h) {
        const HopErrors& e = c.hops[h];
        fmt::print("| {} | {} | {:.2f} % | {:.2f} | {:.1f} % | {:.2f} |\n",
                   ModeLabelName(kHops[h]), e.frequency.size(), internal::Rms(e.frequency),
                   internal::Rms(e.frequency_z), internal::Rms(e.damping),
                   internal::Rms(e.damping_z));
      }
    }
  }
  return 0;
}
