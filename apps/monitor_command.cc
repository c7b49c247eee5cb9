// suspcal monitor: the model-free subspace test of a recording against a healthy one.
#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "apps/commands.h"
#include "suspcal/calibration/calibrate_recording.h"
#include "suspcal/error.h"
#include "suspcal/monitor/monitor.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::apps {
namespace {

struct MonitorArgs {
  std::string reference;
  std::string recording;
  std::string layout;
  std::string vehicle;
  // Of the tested record and of the reference, m/s, for the model; unset: their speed
  // columns', else standing and the record's.
  std::optional<double> speed_m_s;
  std::optional<double> reference_speed_m_s;
  MonitorOptions options;
  std::string band = "body";
  std::string location_test = "sensitivity";
  std::string directional = "loss";
  std::string covariance;  // the band's when empty
  std::string output;
  std::string save_reference;  // the reference's analysis as a file
  std::vector<int> orders;     // several tests, one at each (eq. 9.16)
};

// Each test's options (the order, or each of --orders, at the joint rate), validated.
std::vector<MonitorOptions> TestOptions(const MonitorArgs& args,
                                        const std::vector<int>& orders) {
  std::vector<MonitorOptions> options = MonitorOptionsAtOrders(args.options, orders);
  for (const MonitorOptions& o : options) {
    std::string error;
    if (!o.IsValid(&error)) {
      ThrowBadInput(options.size() > 1 ? fmt::format("--orders {}: {}", o.order, error)
                                       : error);
    }
  }
  return options;
}

bool IsReferenceFile(const std::string& path) {
  return path.size() > 5 && path.compare(path.size() - 5, 5, ".json") == 0;
}

// The references: a reference file as written (of one order or several), or the
// recording analysed at the order, or at each of --orders.
std::vector<MonitorReference> LoadReferences(const MonitorArgs& args,
                                             const CLI::App& cmd) {
  if (!IsReferenceFile(args.reference)) {
    return BuildMonitorReferences(args.reference, TestOptions(args, args.orders));
  }
  for (const char* flag :
       {"--band", "--band-high", "--block-rows", "--first-lag", "--order", "--orders",
        "--null-vectors", "--blocks", "--covariance", "--bootstrap-replicates"}) {
    if (cmd.count(flag) > 0) {
      ThrowBadInput(fmt::format("{}: the reference file {} fixes the analysis", flag,
                                args.reference));
    }
  }
  return ReadMonitorReferences(args.reference);
}

// The band's preset (body: MonitorOptions' defaults; ride: RideBandMonitorOptions), with
// the options given on the command line over it.
MonitorOptions OptionsOf(const MonitorArgs& args, const CLI::App& cmd) {
  if (args.band != "body" && args.band != "ride") {
    ThrowBadInput(fmt::format("--band must be body or ride, got '{}'", args.band));
  }
  MonitorOptions o = args.band == "ride" ? RideBandMonitorOptions() : MonitorOptions();
  o.recording = args.options.recording;
  o.first_lag = args.options.first_lag;
  o.blocks = args.options.blocks;
  o.false_alarm = args.options.false_alarm;
  if (!args.covariance.empty() &&
      !ParseCovarianceMethod(args.covariance, &o.covariance)) {
    ThrowBadInput(fmt::format("--covariance must be bootstrap or first-order, got '{}'",
                              args.covariance));
  }
  o.bootstrap_replicates = args.options.bootstrap_replicates;
  if (cmd.count("--bootstrap-replicates") > 0 &&
      o.covariance != CovarianceMethod::kBootstrap) {
    ThrowBadInput(
        "--bootstrap-replicates needs the bootstrap covariance (--covariance "
        "bootstrap; the ride band's default is first-order)");
  }
  if (cmd.count("--band-high") > 0) o.band_high_hz = args.options.band_high_hz;
  if (cmd.count("--order") > 0) o.order = args.options.order;
  if (cmd.count("--null-vectors") > 0) o.null_vectors = args.options.null_vectors;
  if (cmd.count("--block-rows") > 0) o.block_rows = args.options.block_rows;
  return o;
}

LocationTest LocationTestOf(const std::string& name) {
  if (name == "sensitivity") return LocationTest::kSensitivity;
  if (name == "min-max") return LocationTest::kMinMax;
  ThrowBadInput(
      fmt::format("--location-test must be sensitivity or min-max, got '{}'", name));
}

AlarmSide AlarmSideOf(const std::string& name) {
  AlarmSide side;
  if (ParseAlarmSide(name, &side)) return side;
  ThrowBadInput(fmt::format("--directional must be loss or either, got '{}'", name));
}

// The table of the sensitivity test (eqs. 9.7-9.8) or of the min-max test (eq. 9.10),
// with each part's separability, and the directional alarm (eqs. 9.15, 9.15b).
std::string LocationReport(const ChangeLocation& location, double false_alarm) {
  const bool min_max = location.test == LocationTest::kMinMax;
  std::string out = fmt::format("  {:<22} {:>9} {:>9} {:>10}{}\n",
                                min_max ? "part (others free)" : "part (alone)", "chi2",
                                "p", "change %", min_max ? "  separability" : "");
  for (const PartSensitivity& p : location.parts) {
    out += fmt::format("  {:<22} {:>9.2f} {:>9.2g} {:>+10.1f}", p.part, p.chi2, p.p_value,
                       100 * p.change);
    out += min_max ? fmt::format("  {:>12.3g}\n", p.separability) : "\n";
  }
  out += fmt::format(
      "  Directional alarm (the largest {}'s chi2 against {:.2f}, the level for the "
      "largest of {} at a false-alarm rate of {:g}): {}\n",
      location.side == AlarmSide::kLoss ? "loss" : "part", location.threshold,
      location.parts.size(), false_alarm, location.alarm ? "ALARM" : "no alarm");
  out += location.points_to.empty()
             ? "  No alarm: the change points nowhere in particular.\n"
             : "  The change points to " + location.points_to + ".\n";
  return out;
}

// What the command prints of one order's test.
std::string TestReport(const MonitorArgs& args, const MonitorReference& ref,
                       const OrderTest& t, const MonitorModel* model) {
  const MonitorResult& r = t.result;
  std::string out = fmt::format(
      "Subspace test of {} against {} ({:g}-{:g} Hz analysed at {:g} Hz, {} block "
      "rows from lag {}, order {}, {} covariance):\n"
      "  chi2 = {:.2f} with {} degrees of freedom and {:.1f} for its covariance, "
      "p = {:.3g}; threshold {:.2f} at a false-alarm rate of {:g}: {}\n",
      args.recording, args.reference, ref.band_low_hz, ref.band_high_hz,
      ref.sample_rate_hz, ref.block_rows, ref.first_lag, ref.subspace.cols(),
      CovarianceMethodName(ref.covariance_method), r.chi2, r.dof, r.covariance_dof,
      r.p_value, r.threshold, r.false_alarm,
      r.alarm ? "ALARM (the structure has changed)" : "no alarm");
  if (model != nullptr && !std::isnan(t.unshifted_chi2)) {
    out += fmt::format(
        "  The model's shift from the reference's {:g} m/s to the record's {:g} m/s is "
        "taken out (eq. 9.9); without it chi2 = {:.2f}.\n",
        model->reference_speed_m_s, model->speed_m_s, t.unshifted_chi2);
  }
  if (t.location) out += LocationReport(*t.location, r.false_alarm);
  return out;
}

// The joint verdict of tests at several orders (eq. 9.16).
void PrintJoint(const MonitorArgs& args, const MonitorSummary& summary) {
  const JointMonitorResult& joint = summary.joint;
  std::cout << fmt::format(
      "Joint verdict of the {} orders (each test at {:.3g}, so at most {:g} for any): "
      "{}{}\n",
      summary.tests.size(), summary.tests[0].result.false_alarm, args.options.false_alarm,
      joint.alarm ? "ALARM (the structure has changed)" : "no alarm",
      joint.locations.empty()
          ? ""
          : fmt::format("; directional alarm: {}; {}",
                        joint.directional_alarm ? "ALARM" : "no alarm",
                        joint.points_to.empty()
                            ? "the change points nowhere in particular"
                            : "the change points to " + joint.points_to));
}

void Run(MonitorArgs& args, const CLI::App& cmd) {
  CheckFiles({args.reference, args.recording, args.layout, args.vehicle},
             {{"-o", args.output}, {"--save-reference", args.save_reference}});
  args.options = OptionsOf(args, cmd);
  if (!args.layout.empty())
    args.options.recording.channels = ChannelSpecs(ReadLayout(args.layout));
  std::string error;
  if (!args.options.IsValid(&error)) ThrowBadInput(error);
  const LocationTest test = LocationTestOf(args.location_test);
  const AlarmSide side = AlarmSideOf(args.directional);
  if ((args.speed_m_s || args.reference_speed_m_s) && args.vehicle.empty()) {
    ThrowBadInput("--speed and --reference-speed are the model's: they need --vehicle");
  }
  // Read before any work, so a bad vehicle file is refused at once.
  std::optional<MonitorModel> model;
  if (!args.vehicle.empty()) {
    model.emplace();
    model->vehicle = ReadVehicle(args.vehicle);
    model->layout = LayoutOrCorners(args.layout, model->vehicle);
    // The speeds from the records' speed columns when not given (and checked when),
    // else searched for in the records.
    RecordingOptions reading = args.options.recording;
    reading.channels = ChannelSpecs(model->layout);
    auto speed_of = [&](const std::string& path, const std::optional<double>& given) {
      if (path.empty() || IsReferenceFile(path)) return given;
      const RecordRoad road =
          FindRecordRoad(ScanRecording(path, reading), reading, model->vehicle,
                         model->layout, given, SpectralCalibrationOptions(), RoadDelayOptions());
      if (road.search) {
        std::cout << fmt::format("No speed given for {}: {}\n", path,
                                 road.search->Report(model->vehicle.wheelbase()));
      }
      return std::optional<double>(road.speed_m_s);
    };
    args.speed_m_s = speed_of(args.recording, args.speed_m_s);
    args.reference_speed_m_s = speed_of(args.reference, args.reference_speed_m_s);
  }
  const double speed = args.speed_m_s.value_or(0);
  const double reference_speed = args.reference_speed_m_s.value_or(speed);
  if (model) {
    model->speed_m_s = speed;
    model->reference_speed_m_s = reference_speed;
    model->test = test;
    model->side = side;
  }
  if (cmd.count("--orders") > 0 && cmd.count("--order") > 0) {
    ThrowBadInput("--order and --orders: give one of them");
  }
  if (args.recording.empty() && args.save_reference.empty()) {
    ThrowBadInput("monitor needs a recording to test, or --save-reference");
  }
  std::vector<MonitorReference> references = LoadReferences(args, cmd);
  if (!args.save_reference.empty()) {
    if (references.size() == 1) {
      WriteMonitorReference(args.save_reference, references[0]);
    } else {
      WriteMonitorReferences(args.save_reference, references);
    }
    std::cout << "wrote " << args.save_reference << "\n";
  }
  if (args.recording.empty()) return;
  std::vector<int> orders;
  for (const MonitorReference& r : references)
    orders.push_back(static_cast<int>(r.subspace.cols()));
  const MonitorSummary summary =
      MonitorRecording(references, args.recording, TestOptions(args, orders),
                       model ? &*model : nullptr, args.options.false_alarm);
  for (size_t t = 0; t < summary.tests.size(); ++t)
    std::cout << TestReport(args, references[t], summary.tests[t],
                            model ? &*model : nullptr);
  if (summary.tests.size() > 1) {
    PrintJoint(args, summary);
    if (!args.output.empty()) WriteJointMonitorResult(args.output, summary.joint);
  } else if (!args.output.empty()) {
    const OrderTest& only = summary.tests[0];
    WriteMonitorResult(args.output, only.result,
                       only.location ? &*only.location : nullptr);
  }
  if (!args.output.empty()) std::cout << "wrote " << args.output << "\n";
}

}  // namespace

void AddMonitorCommand(CLI::App& root) {
  auto args = std::make_shared<MonitorArgs>();
  MonitorOptions& o = args->options;
  CLI::App* cmd = root.add_subcommand("monitor",
                                      "Test a recording against a healthy reference "
                                      "recording with the model-free subspace "
                                      "chi2 test (robust to the excitation level)");
  cmd->add_option("--reference", args->reference,
                  "healthy reference recording CSV, or a reference file (.json) written "
                  "by --save-reference, which fixes the analysis")
      ->required();
  cmd->add_option("recording", args->recording, "recording CSV to test");
  cmd->add_option("--save-reference", args->save_reference,
                  "write the reference's analysis as a reference file (.json), so that "
                  "it is not re-analysed for every test");
  cmd->add_option("--layout", args->layout,
                  "sensor layout JSON naming the channels; default FL, FR, RL, RR");
  cmd->add_option("--vehicle", args->vehicle,
                  "also run the sensitivity test: which corner's spring or damper the "
                  "change points to, with the directional alarm along the parts' "
                  "curves (" +
                      VehicleOptionHelp() + ")");
  cmd->add_option("--location-test", args->location_test,
                  "with --vehicle: sensitivity (each part changed alone, along the "
                  "model's curve) or min-max (each part with the other seven free to "
                  "change too along their curves, with its separability; "
                  "docs/monitor.md §2)")
      ->capture_default_str();
  cmd->add_option("--directional", args->directional,
                  "with --vehicle: the changes the directional alarm looks for, loss (a "
                  "part's loss only, as calibrate flags) or either (a loss or a gain; "
                  "docs/monitor.md eq. 9.15b)")
      ->capture_default_str();
  cmd->add_option("--speed", args->speed_m_s,
                  "the tested record's speed on the road, m/s, for the model (needs "
                  "--vehicle): its rear wheels follow the front ones' tracks by "
                  "wheelbase / speed; 0 = standing; default: the record's speed "
                  "column, else the delay found in the record with the model (standing "
                  "when none is found)")
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--reference-speed", args->reference_speed_m_s,
                  "the reference's speed, m/s (default for a recording: its speed column, else "
                  "the delay found in it; for a saved reference: --speed's); "
                  "when it differs, "
                  "the model's shift of the residual for the speed change is taken out "
                  "before the test (needs --vehicle; the nominal vehicle's shift leaves "
                  "many false alarms on cars with manufacturing spread: docs/monitor.md "
                  "§4)")
      ->check(CLI::Range(0.0, 100.0));
  AddRecordingOptions(cmd, &o.recording);
  cmd->add_option(
         "--band", args->band,
         "the band tested: body (0.5-5 Hz, the body modes: order 6, 2 null "
         "vectors) or ride (0.5-20 Hz at 50 Hz: order 8, 4 null vectors, 10 block "
         "rows; far more power for damper losses; docs/monitor.md §5)")
      ->capture_default_str();
  cmd->add_option("--band-high", o.band_high_hz,
                  "upper end of the tested band, Hz (default: the band's)");
  cmd->add_option("--block-rows", o.block_rows,
                  "block rows of the Hankel matrix (default: the band's; body: "
                  "ceil(fs / (2 f_low)))");
  cmd->add_option("--first-lag", o.first_lag,
                  "lag of the Hankel matrix's first block, in analysed samples; above "
                  "the front-to-rear wheel delay it makes the test robust to another "
                  "speed (docs/monitor.md)")
      ->capture_default_str();
  cmd->add_option("--order", o.order,
                  "model order of the reference subspace (default: the band's)");
  cmd->add_option("--orders", args->orders,
                  "test at each of these model orders, as 6,10 (in place of --order; "
                  "--save-reference keeps them all): each test at the rate 1 - (1 - "
                  "false-alarm)^(1 / tests), the alarms joint; docs/monitor.md eq. 9.16")
      ->delimiter(',')
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--null-vectors", o.null_vectors,
                  "left singular vectors beyond the order used by the test (default: "
                  "the band's)");
  cmd->add_option("--blocks", o.blocks, "data blocks per record for the covariance")
      ->capture_default_str();
  cmd->add_option("--covariance", args->covariance,
                  "each record's share of the residual's covariance: bootstrap (its "
                  "blocks resampled and its subspace recomputed) or first-order (the "
                  "SVD's first-order perturbation, which misjudges the scatter where "
                  "two singular values at the order are close; docs/monitor.md §1); "
                  "default: the band's, bootstrap for body, first-order for ride");
  cmd->add_option("--bootstrap-replicates", o.bootstrap_replicates,
                  "resamples of the blocks per record for --covariance bootstrap")
      ->capture_default_str();
  cmd->add_option("--false-alarm", o.false_alarm, "false-alarm rate of the threshold")
      ->capture_default_str();
  cmd->add_option("-o,--output", args->output,
                  "write {chi2, dof, covariance_dof, p_value, threshold, alarm} (with "
                  "--vehicle also directional_side, directional_threshold, "
                  "directional_alarm, points_to and sensitivity) as JSON");
  cmd->callback([args, cmd] { Run(*args, *cmd); });
}

}  // namespace suspcal::apps
