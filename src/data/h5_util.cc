#include "h5_util.h"

#include <cstdint>
#include <cstring>
#include <mutex>
#include <stdexcept>

namespace stamo::data::h5 {

void silence_errors() {
  static std::once_flag once;
  std::call_once(once, [] { H5::Exception::dontPrint(); });
}

namespace {

H5::StrType vlen_string_type() {
  H5::StrType t(H5::PredType::C_S1, H5T_VARIABLE);
  t.setCset(H5T_CSET_UTF8);
  return t;
}

bool has_attr(const H5::H5Object& obj, const std::string& name) {
  return obj.attrExists(name);
}

}  // namespace

H5::Group create_group(const H5::H5Location& parent, const std::string& name) {
  const hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(gcpl, 0);
  const hid_t id = H5Gcreate2(parent.getId(), name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT);
  H5Pclose(gcpl);
  if (id < 0) throw H5::GroupIException("create_group", "cannot create group '" + name + "'");
  return H5::Group(id);
}

H5::DSetCreatPropList untimed_dataset_props() {
  H5::DSetCreatPropList plist;
  H5Pset_obj_track_times(plist.getId(), 0);
  return plist;
}

void write_string_attr(H5::H5Object& obj, const std::string& name, const std::string& value) {
  const H5::StrType t = vlen_string_type();
  H5::Attribute a = obj.createAttribute(name, t, H5::DataSpace(H5S_SCALAR));
  a.write(t, value);
}

void write_string_list_attr(H5::H5Object& obj, const std::string& name,
                            const std::vector<std::string>& values) {
  const H5::StrType t = vlen_string_type();
  if (values.empty()) {
    obj.createAttribute(name, t, H5::DataSpace(H5S_NULL));
    return;
  }
  const hsize_t n = values.size();
  H5::Attribute a = obj.createAttribute(name, t, H5::DataSpace(1, &n));
  std::vector<const char*> ptrs;
  ptrs.reserve(values.size());
  for (const auto& v : values) ptrs.push_back(v.c_str());
  a.write(t, ptrs.data());
}

void write_double_attr(H5::H5Object& obj, const std::string& name, double value) {
  H5::Attribute a =
      obj.createAttribute(name, H5::PredType::IEEE_F64LE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_DOUBLE, &value);
}

void write_int_attr(H5::H5Object& obj, const std::string& name, int64_t value) {
  H5::Attribute a = obj.createAttribute(name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_INT64, &value);
}

void write_uint_attr(H5::H5Object& obj, const std::string& name, uint64_t value) {
  H5::Attribute a = obj.createAttribute(name, H5::PredType::STD_U64LE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_UINT64, &value);
}

void write_float_array_attr(H5::H5Object& obj, const std::string& name,
                            const std::vector<float>& values) {
  if (values.empty()) {
    obj.createAttribute(name, H5::PredType::IEEE_F32LE, H5::DataSpace(H5S_NULL));
    return;
  }
  const hsize_t n = values.size();
  H5::Attribute a = obj.createAttribute(name, H5::PredType::IEEE_F32LE, H5::DataSpace(1, &n));
  a.write(H5::PredType::NATIVE_FLOAT, values.data());
}

void write_string_dataset(H5::Group& group, const std::string& name,
                          const std::vector<std::string>& values) {
  size_t width = 1;
  for (const auto& v : values) width = std::max(width, v.size());
  H5::StrType t(H5::PredType::C_S1, width);
  t.setStrpad(H5T_STR_NULLPAD);
  const hsize_t n = values.size();
  H5::DataSet ds = group.createDataSet(name, t, H5::DataSpace(1, &n), untimed_dataset_props());
  if (values.empty()) return;
  std::vector<char> buf(values.size() * width, '\0');
  for (size_t i = 0; i < values.size(); ++i)
    std::memcpy(buf.data() + i * width, values[i].data(), values[i].size());
  ds.write(buf.data(), t);
}

namespace {

/// Reads `count` strings stored with type `t` through `read(mem_type, buffer)`.
template <typename ReadFn>
std::vector<std::string> read_strings(const H5::DataType& file_type, uint64_t count, const ReadCaps& caps,
                                      const std::string& what, ReadFn read) {
  std::vector<std::string> out;
  if (count == 0) return out;
  if (count > caps.max_values)
    throw std::runtime_error(what + " holds " + std::to_string(count) + " strings, more than the limit " +
                             std::to_string(caps.max_values));
  const H5::StrType st(file_type.getId());
  if (!st.isVariableStr() && st.getSize() > caps.max_string_bytes)
    throw std::runtime_error(what + " has strings of " + std::to_string(st.getSize()) +
                             " bytes, more than the limit " + std::to_string(caps.max_string_bytes));
  if (!st.isVariableStr() && mul_sat(count, st.getSize()) > caps.max_total_bytes)
    throw std::runtime_error(what + " holds " + std::to_string(count) + " strings of " + std::to_string(st.getSize()) +
                             " bytes, more than the limit of " + std::to_string(caps.max_total_bytes) + " bytes");
  if (st.isVariableStr()) {
    std::vector<char*> ptrs(count, nullptr);
    read(st, static_cast<void*>(ptrs.data()));
    for (char* p : ptrs) {
      out.emplace_back(p ? p : "");
      if (p) H5free_memory(p);
    }
  } else {
    const size_t width = st.getSize();
    std::vector<char> buf(count * width + 1, '\0');
    read(st, static_cast<void*>(buf.data()));
    for (size_t i = 0; i < count; ++i) {
      const char* p = buf.data() + i * width;
      out.emplace_back(p, strnlen(p, width));
    }
  }
  return out;
}

uint64_t npoints(const H5::DataSpace& space) {
  if (space.getSimpleExtentType() == H5S_NULL) return 0;
  const hssize_t n = space.getSimpleExtentNpoints();
  return n < 0 ? 0 : static_cast<uint64_t>(n);
}

void check_values(uint64_t n, const ReadCaps& caps, const std::string& what) {
  if (n > caps.max_values)
    throw std::runtime_error(what + " holds " + std::to_string(n) + " values, more than the limit " +
                             std::to_string(caps.max_values));
}

}  // namespace

std::optional<std::string> read_string_attr(const H5::H5Object& obj, const std::string& name,
                                            const ReadCaps& caps) {
  auto list = read_string_list_attr(obj, name, caps);
  if (!list || list->size() != 1) return std::nullopt;
  return (*list)[0];
}

std::optional<std::vector<std::string>> read_string_list_attr(const H5::H5Object& obj,
                                                              const std::string& name,
                                                              const ReadCaps& caps) {
  if (!has_attr(obj, name)) return std::nullopt;
  H5::Attribute a = obj.openAttribute(name);
  if (a.getTypeClass() != H5T_STRING) return std::nullopt;
  const H5::DataType t = a.getDataType();
  return read_strings(t, npoints(a.getSpace()), caps, "attribute '" + name + "'",
                      [&](const H5::DataType& mem, void* buf) { a.read(mem, buf); });
}

std::optional<double> read_number_attr(const H5::H5Object& obj, const std::string& name,
                                       const ReadCaps& caps) {
  auto v = read_number_array_attr(obj, name, caps);
  if (!v || v->size() != 1) return std::nullopt;
  return (*v)[0];
}

std::optional<uint64_t> read_uint_attr(const H5::H5Object& obj, const std::string& name) {
  if (!has_attr(obj, name)) return std::nullopt;
  H5::Attribute a = obj.openAttribute(name);
  if (a.getTypeClass() != H5T_INTEGER || npoints(a.getSpace()) != 1) return std::nullopt;
  uint64_t v = 0;
  a.read(H5::PredType::NATIVE_UINT64, &v);
  return v;
}

std::optional<std::vector<double>> read_number_array_attr(const H5::H5Object& obj,
                                                          const std::string& name,
                                                          const ReadCaps& caps) {
  if (!has_attr(obj, name)) return std::nullopt;
  H5::Attribute a = obj.openAttribute(name);
  const H5T_class_t c = a.getTypeClass();
  if (c != H5T_INTEGER && c != H5T_FLOAT) return std::nullopt;
  const uint64_t n = npoints(a.getSpace());
  check_values(n, caps, "attribute '" + name + "'");
  std::vector<double> v(static_cast<size_t>(n));
  if (!v.empty()) a.read(H5::PredType::NATIVE_DOUBLE, v.data());
  return v;
}

std::vector<std::string> read_string_dataset(const H5::DataSet& ds, const ReadCaps& caps) {
  if (ds.getTypeClass() != H5T_STRING)
    throw std::runtime_error("dataset " + ds.getObjName() + " is not a string array");
  const H5::DataType t = ds.getDataType();
  return read_strings(t, npoints(ds.getSpace()), caps, "dataset " + ds.getObjName(),
                      [&](const H5::DataType& mem, void* buf) { ds.read(buf, mem); });
}

uint64_t mul_sat(uint64_t a, uint64_t b) {
  if (a != 0 && b > UINT64_MAX / a) return UINT64_MAX;
  return a * b;
}

uint64_t chunk_bytes(const H5::DataSet& ds) {
  const H5::DSetCreatPropList plist = ds.getCreatePlist();
  if (plist.getLayout() != H5D_CHUNKED) return 0;
  const int rank = plist.getChunk(0, nullptr);
  if (rank <= 0 || rank > 32) return UINT64_MAX;
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  plist.getChunk(rank, dims.data());
  uint64_t bytes = ds.getDataType().getSize();
  for (hsize_t d : dims) bytes = mul_sat(bytes, d);
  return bytes;
}

std::vector<hsize_t> dims_of(const H5::DataSet& ds) {
  const H5::DataSpace space = ds.getSpace();
  if (space.getSimpleExtentType() != H5S_SIMPLE) return {};
  const int rank = space.getSimpleExtentNdims();
  if (rank <= 0 || rank > H5S_MAX_RANK) return {};
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  if (!dims.empty()) space.getSimpleExtentDims(dims.data());
  return dims;
}

std::string dims_str(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) s += ",";
    s += std::to_string(dims[i]);
  }
  return s + "]";
}

std::vector<std::string> member_names(const H5::Group& group) {
  std::vector<std::string> names;
  const hsize_t n = group.getNumObjs();
  names.reserve(n);
  for (hsize_t i = 0; i < n; ++i) names.push_back(group.getObjnameByIdx(i));
  return names;
}

namespace {
bool child_is(const H5::Group& group, const std::string& name, H5O_type_t type) {
  if (H5Lexists(group.getId(), name.c_str(), H5P_DEFAULT) <= 0) return false;
  try {
    return group.childObjType(name) == type;
  } catch (const H5::Exception&) {
    return false;
  }
}
}  // namespace

bool has_dataset(const H5::Group& group, const std::string& name) {
  return child_is(group, name, H5O_TYPE_DATASET);
}

bool has_group(const H5::Group& group, const std::string& name) {
  return child_is(group, name, H5O_TYPE_GROUP);
}

namespace {
/// The innermost message of HDF5's error stack for this thread ("truncated file: eof = ..."), or "".
std::string innermost_error() {
  std::string msg;
  auto walk = [](unsigned, const H5E_error2_t* err, void* data) -> herr_t {
    if (err && err->desc && *err->desc) *static_cast<std::string*>(data) = err->desc;  // downward: last = innermost
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, walk, &msg);
  for (char& c : msg)
    if (c == '\n' || c == '\r') c = ' ';
  return msg;
}
}  // namespace

std::string describe(const H5::Exception& e) {
  std::string s = e.getFuncName();
  const std::string d = e.getDetailMsg();
  if (!d.empty()) s += (s.empty() ? "" : ": ") + d;
  const std::string inner = innermost_error();
  if (!inner.empty() && s.find(inner) == std::string::npos) s += " (" + inner + ")";
  return s;
}

}  // namespace stamo::data::h5
