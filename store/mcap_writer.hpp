#pragma once
// A writer of MCAP files (https://mcap.dev/spec, version 0): the log format
// Foxglove, Lichtblick and PlotJuggler open. Chunks (compressed with zstd or
// lz4, Debian's libzstd and liblz4, or not at all) with message indexes, a summary section (schemas, channels, statistics, chunk indexes)
// with summary offsets, and every CRC the format has (data section, summary,
// each chunk), so that readers can seek and can tell a truncated or damaged
// file from a good one.
//
// Records are little-endian: opcode (1 byte), length (8 bytes), content.
// The whole file is built in memory and written by the caller (obms-store
// writes it beside the target and renames it, so a failed export leaves no
// half file).

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace store {

/// How chunk records are compressed (the spec's names: "", "zstd", "lz4";
/// lz4 is the LZ4 frame format).
enum class McapCompression : std::uint8_t { none, zstd, lz4 };
/// The spec's name of a compression.
[[nodiscard]] const char* to_string(McapCompression c) noexcept;

class McapWriter {
 public:
  /// `profile` is the MCAP profile ("" for none), `library` names the writer.
  /// `chunk_bytes` is the uncompressed size at which a chunk is closed.
  McapWriter(std::string profile, std::string library, std::size_t chunk_bytes = 1 << 20,
             McapCompression compression = McapCompression::none);

  /// Registers a schema; returns its id (1, 2, ...).
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  /// Registers a channel; returns its id (0, 1, ...).
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  /// One message; log_time/publish_time in nanoseconds. Messages may come in
  /// any order of time (chunk and statistics bounds follow them).
  void add_message(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                   const std::string& data);

  /// Closes the data section and appends summary and footer; returns the
  /// file's bytes. The writer is spent afterwards.
  std::string finish();

  /// Messages added per channel so far.
  [[nodiscard]] const std::map<std::uint16_t, std::uint64_t>& message_counts() const noexcept { return counts_; }

 private:
  struct Schema {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct Channel {
    std::uint16_t id, schema_id;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
  };
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, chunk_offset, chunk_length, index_length, size, compressed_size;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };
  void flush_chunk();

  std::string profile_, library_;
  std::size_t chunk_bytes_;
  McapCompression compression_;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::string out_;  ///< the file so far
  // The open chunk: its records, and per channel (log time, offset in it).
  std::string chunk_;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::vector<ChunkIndex> chunks_;
  std::map<std::uint16_t, std::uint64_t> counts_;
  std::map<std::uint16_t, std::uint32_t> sequence_;
  std::uint64_t messages_ = 0, start_ns_ = 0, end_ns_ = 0;
};

}  // namespace store
