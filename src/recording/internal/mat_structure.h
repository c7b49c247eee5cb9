// The structure of a MATLAB v5 file, checked before libmatio reads it: libmatio
// allocates (and clears) what an element's tag claims before it reads the element, so
// a damaged tag of a few bytes can take gigabytes and seconds.
#ifndef SUSPCAL_RECORDING_INTERNAL_MAT_STRUCTURE_H_
#define SUSPCAL_RECORDING_INTERNAL_MAT_STRUCTURE_H_

#include <string>

namespace suspcal::internal {

// Walks the data elements of the v5 file at `path` (MathWorks, "MAT-File Format",
// 2019: 8-byte tags, the small element form, 8-byte padding) and throws Error (bad
// input) naming the file and the byte offset when an element claims more bytes than
// its file or its enclosing array holds, when a numeric array's dimensions claim more
// elements than its data holds, or when arrays nest deeper than 16. A compressed
// element's tag is checked against the file, and the head of its inflated content (the
// array's flags, dimensions and name, and the tag of its data) against the deflate
// format's largest ratio. A file that is not v5 (v7.3 is HDF5) is left to libmatio.
void CheckMatStructure(const std::string& path);

}  // namespace suspcal::internal

#endif  // SUSPCAL_RECORDING_INTERNAL_MAT_STRUCTURE_H_
