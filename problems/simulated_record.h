// A simulated recording held in memory, for the tests and benchmark programs.
#ifndef SUSPCAL_PROBLEMS_SIMULATED_RECORD_H_
#define SUSPCAL_PROBLEMS_SIMULATED_RECORD_H_

#include <Eigen/Core>
#include <cmath>

#include "suspcal/simulation.h"

namespace suspcal::problems {

// The accelerations (sensors x samples) of Simulate(vehicle, layout, options).
inline Eigen::MatrixXd SimulatedRecord(const Vehicle& vehicle, const SensorLayout& layout,
                                       const SimulationOptions& options) {
  class Collector : public SampleSink {
   public:
    explicit Collector(Eigen::MatrixXd* data) : data_(data) {}
    void Consume(double, const Eigen::Ref<const Eigen::VectorXd>& a) override {
      data_->col(next_++) = a;
    }

   private:
    Eigen::MatrixXd* data_;
    Eigen::Index next_ = 0;
  };
  Eigen::MatrixXd y(layout.size(), std::llround(options.duration * options.sample_rate));
  Collector sink(&y);
  Simulate(vehicle, layout, options, &sink);
  return y;
}

}  // namespace suspcal::problems

#endif  // SUSPCAL_PROBLEMS_SIMULATED_RECORD_H_
