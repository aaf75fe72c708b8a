#include "store/mcap_writer.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <boost/crc.hpp>
#include <stdexcept>

namespace store {

namespace {

// The record opcodes this writer emits (MCAP spec, "Records").
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};
// A chunk's records as the chunk carries them. The libraries fail only on
// exhausted memory with these bounds; that is thrown, as std::string would.
std::string compress(McapCompression c, const std::string& in) {
  std::string out;
  switch (c) {
    case McapCompression::none:
      return in;
    case McapCompression::zstd: {
      out.resize(ZSTD_compressBound(in.size()));
      // Level 3, zstd's default: most of the gain for little CPU.
      const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
      if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
      out.resize(n);
      return out;
    }
    case McapCompression::lz4: {
      out.resize(LZ4F_compressFrameBound(in.size(), nullptr));
      const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), nullptr);
      if (LZ4F_isError(n)) throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(n));
      out.resize(n);
      return out;
    }
  }
  return in;
}

constexpr char kMagic[] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

template <class T>
void put(std::string& s, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) s.push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xffu));
}
void put_string(std::string& s, const std::string& v) {
  put<std::uint32_t>(s, static_cast<std::uint32_t>(v.size()));
  s += v;
}
void put_map(std::string& s, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_string(body, k);
    put_string(body, v);
  }
  put_string(s, body);  // a map is prefixed by its byte length, like a string
}
void put_record(std::string& s, Op op, const std::string& content) {
  s.push_back(static_cast<char>(op));
  put<std::uint64_t>(s, content.size());
  s += content;
}
std::uint32_t crc32(const char* data, std::size_t n) {
  boost::crc_32_type crc;  // CRC-32 (IEEE 802.3), as MCAP specifies
  crc.process_bytes(data, n);
  return crc.checksum();
}

std::string schema_content(std::uint16_t id, const std::string& name, const std::string& encoding, const std::string& data) {
  std::string c;
  put<std::uint16_t>(c, id);
  put_string(c, name);
  put_string(c, encoding);
  put_string(c, data);  // uint32 length + bytes
  return c;
}
std::string channel_content(std::uint16_t id, std::uint16_t schema_id, const std::string& topic,
                            const std::string& encoding, const std::map<std::string, std::string>& metadata) {
  std::string c;
  put<std::uint16_t>(c, id);
  put<std::uint16_t>(c, schema_id);
  put_string(c, topic);
  put_string(c, encoding);
  put_map(c, metadata);
  return c;
}

}  // namespace

const char* to_string(McapCompression c) noexcept {
  switch (c) {
    case McapCompression::zstd:
      return "zstd";
    case McapCompression::lz4:
      return "lz4";
    case McapCompression::none:
      break;
  }
  return "";
}

McapWriter::McapWriter(std::string profile, std::string library, std::size_t chunk_bytes, McapCompression compression)
    : profile_(std::move(profile)),
      library_(std::move(library)),
      chunk_bytes_(std::max<std::size_t>(chunk_bytes, 1024)),
      compression_(compression) {
  out_.append(kMagic, sizeof kMagic);
  std::string h;
  put_string(h, profile_);
  put_string(h, library_);
  put_record(out_, kHeader, h);
}

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);  // 0 means "no schema"
  schemas_.push_back({id, name, encoding, data});
  // Also in the data section, before any message that uses it, so that a
  // streaming reader (or one of a file cut short) knows it.
  put_record(out_, kSchema, schema_content(id, name, encoding, data));
  return id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& encoding,
                                      const std::map<std::string, std::string>& metadata) {
  const auto id = static_cast<std::uint16_t>(channels_.size());
  channels_.push_back({id, schema_id, topic, encoding, metadata});
  put_record(out_, kChannel, channel_content(id, schema_id, topic, encoding, metadata));
  return id;
}

void McapWriter::add_message(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                             const std::string& data) {
  if (chunk_.empty()) {
    chunk_start_ns_ = log_time_ns;
    chunk_end_ns_ = log_time_ns;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  if (messages_ == 0) start_ns_ = end_ns_ = log_time_ns;
  start_ns_ = std::min(start_ns_, log_time_ns);
  end_ns_ = std::max(end_ns_, log_time_ns);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  std::string m;
  put<std::uint16_t>(m, channel_id);
  put<std::uint32_t>(m, sequence_[channel_id]++);
  put<std::uint64_t>(m, log_time_ns);
  put<std::uint64_t>(m, publish_time_ns);
  m += data;  // the rest of the record
  put_record(chunk_, kMessage, m);
  ++counts_[channel_id];
  ++messages_;
  if (chunk_.size() >= chunk_bytes_) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (chunk_.empty()) return;
  ChunkIndex idx{};
  idx.start_ns = chunk_start_ns_;
  idx.end_ns = chunk_end_ns_;
  idx.chunk_offset = out_.size();
  idx.size = chunk_.size();
  std::string c;
  put<std::uint64_t>(c, chunk_start_ns_);
  put<std::uint64_t>(c, chunk_end_ns_);
  put<std::uint64_t>(c, chunk_.size());  // uncompressed size
  put<std::uint32_t>(c, crc32(chunk_.data(), chunk_.size()));
  const std::string records = compress(compression_, chunk_);
  idx.compressed_size = records.size();
  put_string(c, to_string(compression_));
  put<std::uint64_t>(c, records.size());
  c += records;
  put_record(out_, kChunk, c);
  idx.chunk_length = out_.size() - idx.chunk_offset;
  // One message index per channel in the chunk, right after it.
  const std::uint64_t index_start = out_.size();
  for (const auto& [channel, entries] : chunk_index_) {
    idx.index_offsets[channel] = out_.size();
    std::string mi;
    put<std::uint16_t>(mi, channel);
    put<std::uint32_t>(mi, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, offset] : entries) {
      put<std::uint64_t>(mi, t);
      put<std::uint64_t>(mi, offset);
    }
    put_record(out_, kMessageIndex, mi);
  }
  idx.index_length = out_.size() - index_start;
  chunks_.push_back(std::move(idx));
  chunk_.clear();
  chunk_index_.clear();
}

std::string McapWriter::finish() {
  flush_chunk();
  std::string de;
  put<std::uint32_t>(de, crc32(out_.data(), out_.size()));  // everything before the Data End record
  put_record(out_, kDataEnd, de);

  const std::uint64_t summary_start = out_.size();
  struct Group {
    Op op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](Op op, auto&& write) {
    const std::uint64_t start = out_.size();
    write();
    if (out_.size() > start) groups.push_back({op, start, out_.size() - start});
  };
  group(kSchema, [&] {
    for (const auto& s : schemas_) put_record(out_, kSchema, schema_content(s.id, s.name, s.encoding, s.data));
  });
  group(kChannel, [&] {
    for (const auto& c : channels_) put_record(out_, kChannel, channel_content(c.id, c.schema_id, c.topic, c.encoding, c.metadata));
  });
  group(kStatistics, [&] {
    std::string st;
    put<std::uint64_t>(st, messages_);
    put<std::uint16_t>(st, static_cast<std::uint16_t>(schemas_.size()));
    put<std::uint32_t>(st, static_cast<std::uint32_t>(channels_.size()));
    put<std::uint32_t>(st, 0);  // attachments
    put<std::uint32_t>(st, 0);  // metadata records
    put<std::uint32_t>(st, static_cast<std::uint32_t>(chunks_.size()));
    put<std::uint64_t>(st, start_ns_);
    put<std::uint64_t>(st, end_ns_);
    std::string counts;
    for (const auto& [channel, n] : counts_) {
      put<std::uint16_t>(counts, channel);
      put<std::uint64_t>(counts, n);
    }
    put_string(st, counts);  // map<uint16, uint64>, byte-length prefixed
    put_record(out_, kStatistics, st);
  });
  group(kChunkIndex, [&] {
    for (const auto& c : chunks_) {
      std::string ci;
      put<std::uint64_t>(ci, c.start_ns);
      put<std::uint64_t>(ci, c.end_ns);
      put<std::uint64_t>(ci, c.chunk_offset);
      put<std::uint64_t>(ci, c.chunk_length);
      std::string offsets;
      for (const auto& [channel, offset] : c.index_offsets) {
        put<std::uint16_t>(offsets, channel);
        put<std::uint64_t>(offsets, offset);
      }
      put_string(ci, offsets);
      put<std::uint64_t>(ci, c.index_length);
      put_string(ci, to_string(compression_));
      put<std::uint64_t>(ci, c.compressed_size);
      put<std::uint64_t>(ci, c.size);
      put_record(out_, kChunkIndex, ci);
    }
  });
  const std::uint64_t summary_offset_start = out_.size();
  for (const auto& g : groups) {
    std::string so;
    put<std::uint8_t>(so, g.op);
    put<std::uint64_t>(so, g.start);
    put<std::uint64_t>(so, g.length);
    put_record(out_, kSummaryOffset, so);
  }
  // Footer: its CRC covers the summary through summary_offset_start.
  out_.push_back(static_cast<char>(kFooter));
  put<std::uint64_t>(out_, 20);
  put<std::uint64_t>(out_, summary_start);
  put<std::uint64_t>(out_, summary_offset_start);
  put<std::uint32_t>(out_, crc32(out_.data() + summary_start, out_.size() - summary_start));
  out_.append(kMagic, sizeof kMagic);
  return std::move(out_);
}

}  // namespace store
