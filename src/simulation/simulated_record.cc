#include "suspcal/simulation/simulated_record.h"

#include <fmt/format.h>

#include <cmath>
#include <memory>

#include "internal/atomic_file.h"
#include "suspcal/error.h"
#include "suspcal/simulation/road.h"

namespace suspcal {

SimulationSummary SimulateToFile(const Vehicle& vehicle, const SensorLayout& layout,
                                 const SimulationOptions& options,
                                 const std::string& recording_path,
                                 const std::string& truth_path) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput(error);
  const LoggerEffects& logger = options.logger;
  std::vector<std::string> comments = {
      "suspcal simulated recording; " +
          (logger.active() ? logger.Describe() : "accelerations in m/s^2, time in s"),
      fmt::format("vehicle: {}", vehicle.name),
      fmt::format("sampling_rate_hz: {:g}", options.sample_rate_hz),
      fmt::format("road: {}", DescribeRoad(options.road)),
      fmt::format("noise_snr_db: {}", options.noise_snr_db
                                          ? fmt::format("{:g}", *options.noise_snr_db)
                                          : "none"),
      fmt::format("seed: {}", options.seed)};
  for (const Fault& fault : options.faults) {
    comments.push_back("fault: " + FaultToString(fault));
  }
  std::unique_ptr<internal::AtomicFile> truth;
  if (!truth_path.empty()) truth = std::make_unique<internal::AtomicFile>(truth_path);
  const bool mat = recording_path.size() > 4 &&
                   recording_path.compare(recording_path.size() - 4, 4, ".mat") == 0;
  std::vector<std::string> columns = layout.names();
  if (logger.speed_column) columns.push_back("speed");
  std::unique_ptr<CsvRecordingWriter> csv;
  std::unique_ptr<MatRecordingWriter> matlab;
  SampleSink* writer = nullptr;
  if (mat) {
    matlab = std::make_unique<MatRecordingWriter>(recording_path, columns,
                                                  MatVersion::kV5, logger.time_column());
    writer = matlab.get();
  } else {
    csv = std::make_unique<CsvRecordingWriter>(recording_path, columns, comments,
                                               logger.time_column());
    writer = csv.get();
  }
  // A logger that changes the clock picks its stamps from a finer run.
  SimulationOptions run = options;
  run.sample_rate_hz = LoggerGridRate(logger, options.sample_rate_hz);
  run.logger = LoggerEffects();
  std::vector<bool> accelerations;
  for (const Sensor& s : layout.sensors) accelerations.push_back(!IsAngularRate(s.kind));
  LoggerSink logged(logger, options.sample_rate_hz, options.duration_s, options.seed,
                    accelerations, options.road, writer);
  const SimulationSummary summary =
      Simulate(vehicle, layout, run, logger.active() ? &logged : writer);
  if (truth) {
    truth->Write(TruthJson(vehicle, layout, options, summary));
    truth->Flush();  // a full disk fails here, before the recording is committed
  }
  if (mat) matlab->Commit();
  else csv->Commit();
  if (truth) truth->Commit();
  return summary;
}

Eigen::MatrixXd SimulatedRecord(const Vehicle& vehicle, const SensorLayout& layout,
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
  Eigen::MatrixXd y(layout.size(), std::llround(options.duration_s * options.sample_rate_hz));
  Collector sink(&y);
  Simulate(vehicle, layout, options, &sink);
  return y;
}

RecordingInfo SimulatedRecordInfo(const SensorLayout& layout,
                                  const SimulationOptions& options,
                                  const Eigen::MatrixXd& record,
                                  const std::string& name) {
  RecordingInfo info;
  info.path = name;
  info.channels = layout.names();
  info.specs = ChannelSpecs(layout);
  info.sample_rate_hz = options.sample_rate_hz;
  info.samples = record.cols();
  return info;
}

}  // namespace suspcal
