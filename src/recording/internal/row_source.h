// The rows of a recording file as they are stored, before units, clock and trend:
// time stamps in the file's unit and the wanted channels' numbers.
#ifndef SUSPCAL_RECORDING_INTERNAL_ROW_SOURCE_H_
#define SUSPCAL_RECORDING_INTERNAL_ROW_SOURCE_H_

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "recording/internal/columns.h"

namespace suspcal::internal {

class RowSource {
 public:
  virtual ~RowSource() = default;

  const ColumnMap& columns() const { return columns_; }
  bool has_time() const { return columns_.time_column >= 0; }
  bool has_speed() const { return columns_.speed_column >= 0; }
  // Reads the next row; false at the end. Throws Error (bad input) naming the file and
  // the row for a ragged row or a cell that is not a finite number.
  virtual bool Next(double* time, Eigen::Ref<Eigen::VectorXd> values) = 0;
  // The speed cell of the row last read, in the column's unit (has_speed() only).
  virtual double speed() const = 0;
  // The line (CSV) or the 1-based index (MATLAB) of the row last read.
  virtual long position() const = 0;
  // "file:line" (CSV) or "file: row N" (MATLAB), for messages.
  virtual std::string Where(long position) const = 0;
  // What a row is called in messages: "line" or "row".
  virtual const char* row_noun() const = 0;

 protected:
  ColumnMap columns_;
};

// A CSV file, or a MATLAB file for a path ending in .mat. Throws Error (bad input) naming
// the file for one that cannot be opened or whose header lacks a wanted channel.
std::unique_ptr<RowSource> OpenRowSource(const std::string& path,
                                         const std::vector<std::string>& wanted);

std::unique_ptr<RowSource> OpenCsvSource(const std::string& path,
                                         const std::vector<std::string>& wanted);
std::unique_ptr<RowSource> OpenMatSource(const std::string& path,
                                         const std::vector<std::string>& wanted);

}  // namespace suspcal::internal

#endif  // SUSPCAL_RECORDING_INTERNAL_ROW_SOURCE_H_
