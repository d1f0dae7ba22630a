#include "cdr.h"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <cstdlib>
#include <cstring>
#include <memory>

namespace stamo::fuzz {
namespace {

const dds_topic_descriptor_t& desc() { return stamo_msg_PlanRequest_desc; }

}  // namespace

CdrRequest::~CdrRequest() {
  if (sample_) {
    dds_stream_free_sample(sample_, desc().m_ops);
    std::free(sample_);
  }
}

bool CdrRequest::read(const uint8_t* data, size_t size) {
  if (sample_ || size < 4 || size > (1u << 28)) return false;
  // Encapsulation identifier (big endian on the wire): the type is @final, so Cyclone
  // accepts plain CDR only: CDR_BE 0, CDR_LE 1 (XCDR1) and CDR2_BE 6, CDR2_LE 7 (XCDR2).
  const unsigned id = (unsigned{data[0]} << 8) | data[1];
  uint32_t xcdr = 0;
  switch (id) {
    case 0x0000: case 0x0001: xcdr = 1; break;
    case 0x0006: case 0x0007: xcdr = 2; break;
    default: return false;
  }
  const bool bswap = (id & 1u) == 0;  // this host is little endian
  const uint32_t pad = ((unsigned{data[2]} << 8) | data[3]) & 2u;
  const uint32_t body = static_cast<uint32_t>(size - 4);
  if (body < pad) return false;
  // Cyclone keeps the body in an 8-byte aligned buffer and normalizes it in place.
  std::unique_ptr<uint64_t[]> buf(new uint64_t[body / 8 + 1]);
  std::memcpy(buf.get(), data + 4, body);
  char* bytes = reinterpret_cast<char*>(buf.get());
  uint32_t actual = 0;
  if (dds_stream_normalize_data(bytes, &actual, body - pad, bswap, xcdr, desc().m_ops) == nullptr) return false;
  dds_istream_t is;
  dds_istream_init(&is, actual, bytes, xcdr);
  sample_ = static_cast<stamo_msg_PlanRequest*>(std::calloc(1, desc().m_size));
  dds_stream_read(&is, reinterpret_cast<char*>(sample_), desc().m_ops);
  dds_istream_fini(&is);
  return true;
}

std::vector<uint8_t> write_cdr(const stamo_msg_PlanRequest& msg) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, 1);
  dds_stream_writeLE(&os, reinterpret_cast<const char*>(&msg), desc().m_ops);
  std::vector<uint8_t> out = {0x00, 0x01, 0x00, 0x00};
  out.insert(out.end(), os.x.m_buffer, os.x.m_buffer + os.x.m_index);
  dds_ostreamLE_fini(&os);
  return out;
}

}  // namespace stamo::fuzz
