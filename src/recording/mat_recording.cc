// MATLAB recordings (v5 and v7.3) through libmatio: one numeric vector per channel, an
// optional time vector, all of one length. The wanted variables are read whole.
#include <fmt/format.h>
#include <matio.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>

#include "recording/internal/mat_structure.h"
#include "recording/internal/row_source.h"
#include "suspcal/error.h"

namespace suspcal::internal {
namespace {

struct MatCloser {
  void operator()(mat_t* mat) const { Mat_Close(mat); }
};
struct VarFreer {
  void operator()(matvar_t* var) const { Mat_VarFree(var); }
};
using MatFile = std::unique_ptr<mat_t, MatCloser>;
using MatVar = std::unique_ptr<matvar_t, VarFreer>;

template <typename T>
void CopyAs(const void* data, size_t n, std::vector<double>* out) {
  const T* typed = static_cast<const T*>(data);
  out->assign(typed, typed + n);
}

// The elements of a numeric vector variable as doubles; false for anything else.
bool NumericVector(const matvar_t& var, std::vector<double>* out) {
  if (var.isComplex || var.isLogical || var.data == nullptr || var.rank > 2) return false;
  size_t n = 1, longest = 0;
  for (int d = 0; d < var.rank; ++d) {
    n *= var.dims[d];
    longest = std::max(longest, var.dims[d]);
  }
  if (n != longest) return false;  // a matrix, not a vector
  switch (var.class_type) {
    case MAT_C_DOUBLE: CopyAs<double>(var.data, n, out); return true;
    case MAT_C_SINGLE: CopyAs<float>(var.data, n, out); return true;
    case MAT_C_INT8: CopyAs<std::int8_t>(var.data, n, out); return true;
    case MAT_C_UINT8: CopyAs<std::uint8_t>(var.data, n, out); return true;
    case MAT_C_INT16: CopyAs<std::int16_t>(var.data, n, out); return true;
    case MAT_C_UINT16: CopyAs<std::uint16_t>(var.data, n, out); return true;
    case MAT_C_INT32: CopyAs<std::int32_t>(var.data, n, out); return true;
    case MAT_C_UINT32: CopyAs<std::uint32_t>(var.data, n, out); return true;
    case MAT_C_INT64: CopyAs<std::int64_t>(var.data, n, out); return true;
    case MAT_C_UINT64: CopyAs<std::uint64_t>(var.data, n, out); return true;
    default: return false;
  }
}

class MatSource : public RowSource {
 public:
  MatSource(const std::string& path, const std::vector<std::string>& wanted)
      : path_(path) {
    CheckMatStructure(path);
    MatFile mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
    if (!mat) {
      ThrowBadInput(fmt::format("cannot open recording {} as a MATLAB file", path));
    }
    std::vector<std::string> names;
    while (MatVar info{Mat_VarReadNextInfo(mat.get())}) {
      if (info->name != nullptr) names.emplace_back(info->name);
    }
    if (names.empty()) ThrowBadInput(fmt::format("{}: no variables", path));
    columns_ = MapColumns(names, wanted, path, "variable", "the file's variables");
    std::vector<int> read = columns_.channel_columns;
    if (has_time()) read.insert(read.begin(), columns_.time_column);
    if (has_speed()) read.push_back(columns_.speed_column);
    for (int column : read) {
      const std::string& name = names[column];
      MatVar var(Mat_VarRead(mat.get(), name.c_str()));
      std::vector<double> values;
      if (!var || !NumericVector(*var, &values)) {
        ThrowBadInput(fmt::format("{}: variable {} is not a numeric vector (real, "
                                  "one row or one column)",
                                  path, name));
      }
      if (!data_.empty() && values.size() != data_.front().size()) {
        ThrowBadInput(fmt::format("{}: variable {} has {} elements, {} has {}", path,
                                  name, values.size(), names[read.front()],
                                  data_.front().size()));
      }
      for (size_t k = 0; k < values.size(); ++k) {
        if (!std::isfinite(values[k])) {
          ThrowBadInput(fmt::format("{}: variable {}, element {}: {} is not a finite "
                                    "number",
                                    path, name, k + 1, values[k]));
        }
      }
      data_.push_back(std::move(values));
    }
  }

  bool Next(double* time, Eigen::Ref<Eigen::VectorXd> values) override {
    if (data_.empty() || row_ >= data_.front().size()) return false;
    size_t v = 0;
    if (has_time()) *time = data_[v++][row_];
    for (Eigen::Index c = 0; c < values.size(); ++c) values(c) = data_[v++][row_];
    if (has_speed()) speed_ = data_[v][row_];
    ++row_;
    return true;
  }

  double speed() const override { return speed_; }

  long position() const override { return static_cast<long>(row_); }
  std::string Where(long position) const override {
    return fmt::format("{}: row {}", path_, position);
  }
  const char* row_noun() const override { return "row"; }

 private:
  std::string path_;
  // Time first when present, then the channels, then the speed when present.
  std::vector<std::vector<double>> data_;
  size_t row_ = 0;
  double speed_ = 0;
};

}  // namespace

std::unique_ptr<RowSource> OpenMatSource(const std::string& path,
                                         const std::vector<std::string>& wanted) {
  return std::make_unique<MatSource>(path, wanted);
}

}  // namespace suspcal::internal

namespace suspcal {

MatRecordingWriter::MatRecordingWriter(std::string path, std::vector<std::string> channels,
                                       MatVersion version, std::string time_variable)
    : path_(std::move(path)),
      channels_(std::move(channels)),
      version_(version),
      time_variable_(std::move(time_variable)),
      values_(channels_.size()) {}

MatRecordingWriter::~MatRecordingWriter() = default;

void MatRecordingWriter::Consume(double time,
                                 const Eigen::Ref<const Eigen::VectorXd>& accelerations) {
  time_.push_back(time);
  for (size_t c = 0; c < values_.size(); ++c) values_[c].push_back(accelerations(c));
}

void MatRecordingWriter::Commit() {
  const std::string temp = path_ + ".partial";
  using internal::MatFile;
  using internal::MatVar;
  {
    MatFile mat(Mat_CreateVer(temp.c_str(), nullptr,
                              version_ == MatVersion::kV73 ? MAT_FT_MAT73 : MAT_FT_MAT5));
    if (!mat) ThrowBadInput(fmt::format("cannot create {}", path_));
    auto write = [&](const std::string& name, std::vector<double>& column) {
      size_t dims[2] = {column.size(), 1};
      MatVar var(Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                               column.data(), MAT_F_DONT_COPY_DATA));
      if (!var || Mat_VarWrite(mat.get(), var.get(), MAT_COMPRESSION_NONE) != 0) {
        std::remove(temp.c_str());
        ThrowComputation(fmt::format("cannot write variable {} to {}", name, path_));
      }
    };
    write(time_variable_, time_);
    for (size_t c = 0; c < channels_.size(); ++c) write(channels_[c], values_[c]);
  }
  if (std::rename(temp.c_str(), path_.c_str()) != 0) {
    std::remove(temp.c_str());
    ThrowComputation(fmt::format("cannot rename {} onto {}", temp, path_));
  }
}

}  // namespace suspcal
