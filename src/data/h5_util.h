// Internal helpers around the HDF5 C++ API shared by the dataset writer and reader.
#pragma once

#include <H5Cpp.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace stamo::data::h5 {

/// Turns off HDF5's automatic printing of its error stack (once per process).
void silence_errors();

/// Creates a group that records no modification times (so equal content gives equal bytes).
H5::Group create_group(const H5::H5Location& parent, const std::string& name);
/// Dataset creation properties without time tracking (add chunking/filters to it).
H5::DSetCreatPropList untimed_dataset_props();

/// Writes a scalar variable-length UTF-8 string attribute.
void write_string_attr(H5::H5Object& obj, const std::string& name, const std::string& value);
/// Writes a 1-D variable-length string array attribute (H5S_NULL when empty).
void write_string_list_attr(H5::H5Object& obj, const std::string& name,
                            const std::vector<std::string>& values);
void write_double_attr(H5::H5Object& obj, const std::string& name, double value);
void write_int_attr(H5::H5Object& obj, const std::string& name, int64_t value);
void write_uint_attr(H5::H5Object& obj, const std::string& name, uint64_t value);
void write_float_array_attr(H5::H5Object& obj, const std::string& name,
                            const std::vector<float>& values);
/// Writes a 1-D dataset of fixed-length NUL-padded strings (numpy "S<n>", as robomimic's masks).
void write_string_dataset(H5::Group& group, const std::string& name,
                          const std::vector<std::string>& values);

/// Bounds on what the attribute/string readers below allocate from a file's declarations;
/// exceeding one throws std::runtime_error naming the object.
struct ReadCaps {
  uint64_t max_values = 1 << 16;        ///< entries of one attribute or string dataset
  uint64_t max_string_bytes = 1 << 16;  ///< width of a fixed-length string
  uint64_t max_total_bytes = 16 << 20;  ///< all fixed-length strings of one attribute or dataset
};

/// Reads a string attribute (fixed or variable length); nullopt when absent or not a string.
std::optional<std::string> read_string_attr(const H5::H5Object& obj, const std::string& name,
                                            const ReadCaps& caps = {});
/// Reads a string-list attribute (1-D array of strings, or one string); nullopt when absent.
std::optional<std::vector<std::string>> read_string_list_attr(const H5::H5Object& obj,
                                                              const std::string& name,
                                                              const ReadCaps& caps = {});
/// Reads a numeric scalar attribute (any numeric type); nullopt when absent.
std::optional<double> read_number_attr(const H5::H5Object& obj, const std::string& name,
                                       const ReadCaps& caps = {});
/// Reads an integer scalar attribute exactly as uint64; nullopt when absent or not an integer.
std::optional<uint64_t> read_uint_attr(const H5::H5Object& obj, const std::string& name);
/// Reads a numeric 1-D attribute; nullopt when absent.
std::optional<std::vector<double>> read_number_array_attr(const H5::H5Object& obj,
                                                          const std::string& name,
                                                          const ReadCaps& caps = {});
/// Reads a 1-D dataset of strings (fixed or variable length).
std::vector<std::string> read_string_dataset(const H5::DataSet& ds, const ReadCaps& caps = {});

/// Bytes of one storage chunk of a chunked dataset (0 for other layouts), in 64 bits
/// (saturating at UINT64_MAX).
uint64_t chunk_bytes(const H5::DataSet& ds);
/// a * b, saturating at UINT64_MAX (sizes declared by a file, checked against caps).
uint64_t mul_sat(uint64_t a, uint64_t b);

/// Dimensions of a dataset's dataspace.
std::vector<hsize_t> dims_of(const H5::DataSet& ds);
/// "[a,b,c]" for messages.
std::string dims_str(const std::vector<hsize_t>& dims);
/// Names of the links of a group, in HDF5's (alphabetical) order.
std::vector<std::string> member_names(const H5::Group& group);
/// Whether `name` is a direct child of `group` that is a dataset (or a group, for the second).
bool has_dataset(const H5::Group& group, const std::string& name);
bool has_group(const H5::Group& group, const std::string& name);

/// "func: detail" from an HDF5 exception.
std::string describe(const H5::Exception& e);

}  // namespace stamo::data::h5
