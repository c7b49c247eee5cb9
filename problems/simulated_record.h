// A simulated recording held in memory, for the tests and benchmark programs.
#ifndef SUSPCAL_PROBLEMS_SIMULATED_RECORD_H_
#define SUSPCAL_PROBLEMS_SIMULATED_RECORD_H_

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "suspcal/recording.h"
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

// What IdentifyData needs to know of such a record: its channels (the layout's names),
// rate and length; `name` stands for the file in messages.
inline RecordingInfo SimulatedRecordInfo(const SensorLayout& layout,
                                         const SimulationOptions& options,
                                         const Eigen::MatrixXd& record,
                                         const std::string& name = "simulated") {
  RecordingInfo info;
  info.path = name;
  info.channels = layout.names();
  info.sample_rate = options.sample_rate;
  info.samples = record.cols();
  return info;
}

}  // namespace suspcal::problems

#endif  // SUSPCAL_PROBLEMS_SIMULATED_RECORD_H_
