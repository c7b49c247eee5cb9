// Speed of the simulator: a 10-minute, 100 Hz recording of the reference sedan.
#include <benchmark/benchmark.h>

#include "suspcal/simulation/simulation.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

void BM_SimulateTenMinutes(benchmark::State& state) {
  const suspcal::Vehicle vehicle = suspcal::ReadVehicle("reference");
  const suspcal::SensorLayout layout = suspcal::CornerLayout(vehicle);
  suspcal::SimulationOptions options;
  options.noise_snr_db = 30;
  for (auto _ : state) {
    benchmark::DoNotOptimize(suspcal::Simulate(vehicle, layout, options, nullptr));
  }
}
BENCHMARK(BM_SimulateTenMinutes)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
