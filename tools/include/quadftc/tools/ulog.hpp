#pragma once
/// @file ulog.hpp
/// @brief Reader for PX4 ULog (.ulg) files: header, definitions and data sections.
///
/// DESKTOP ONLY (std::string, std::vector, std::map); not part of the umbrella quadftc.hpp.
/// The format is the one of the PX4 documentation page "ULog File Format" (docs/replay.md
/// summarises what is read and what is skipped):
/// - 16-byte header: magic 'U' 'L' 'o' 'g' 0x01 0x12 0x35, version byte, uint64 start time [us].
/// - Then a stream of messages, each with a 3-byte header (uint16 msg_size, uint8 msg_type)
///   followed by msg_size payload bytes. Types read: 'B' flag bits, 'F' format, 'I' info,
///   'M' multi-part info, 'P' parameter, 'Q' parameter default, 'A' add logged message,
///   'R' remove logged message, 'D' data, 'L' logging, 'C' tagged logging, 'S' sync,
///   'O' dropout. Unknown types are skipped by their size, as the spec asks.
/// - Everything little-endian and packed (no alignment); a format is
///   "name:type field;type field;..." with C types, fixed arrays "type[n]", and nested
///   formats by name. Fields named "_padding*" carry no data; a trailing padding field may
///   be left out of a data message, so data messages may be shorter than the format.
///
/// Errors (no exceptions): parse() returns false with error() naming the byte offset and
/// what was wrong: bad magic, truncated header or message, a format that does not parse,
/// an unknown field type, nested formats that recurse or exceed the depth limit, an 'A' for
/// an unknown format, data for a message id never added, data shorter than its fixed
/// fields, an incompatible flag bit this reader does not implement. A file that ends in
/// the middle of a message is an error (truncated()), with the messages before it kept.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace quadftc::tools::ulog {

/// The C types of the format.
enum class BaseType : std::uint8_t { int8, uint8, int16, uint16, int32, uint32, int64, uint64, f32, f64, boolean, character, nested };

/// Size in bytes of a base type (0 for nested).
[[nodiscard]] inline std::size_t base_type_size(BaseType t) noexcept {
  switch (t) {
    case BaseType::int8:
    case BaseType::uint8:
    case BaseType::boolean:
    case BaseType::character: return 1;
    case BaseType::int16:
    case BaseType::uint16: return 2;
    case BaseType::int32:
    case BaseType::uint32:
    case BaseType::f32: return 4;
    case BaseType::int64:
    case BaseType::uint64:
    case BaseType::f64: return 8;
    case BaseType::nested: return 0;
  }
  return 0;
}

/// One field of a format as written ("float[3] gyro_rad").
struct Field {
  std::string type_name;  ///< "float", "uint64_t", or a nested format's name
  std::string name;
  BaseType type = BaseType::uint8;
  std::size_t count = 1;     ///< array length (1 for a scalar)
  bool is_array = false;
};

/// A format definition ('F' message).
struct Format {
  std::string name;
  std::vector<Field> fields;
};

/// A leaf of a flattened format: a base-type scalar or array at a byte offset of the
/// payload (after the 2-byte msg_id). Nested fields are named "outer.inner",
/// array-of-nested elements "outer[i].inner".
struct FlatField {
  std::string path;
  BaseType type = BaseType::uint8;
  std::size_t offset = 0;
  std::size_t count = 1;
  bool padding = false;
};

/// A logged message ('A'): its id, instance and format, flattened.
struct Subscription {
  std::uint16_t msg_id = 0;
  std::uint8_t multi_id = 0;
  std::string name;
  std::vector<FlatField> layout;
  std::size_t size = 0;            ///< full size of the flattened format [bytes]
  std::size_t required_size = 0;   ///< size without a trailing padding field
  std::size_t timestamp_field = static_cast<std::size_t>(-1);  ///< index in layout of "timestamp"
  /// Data messages: offset of the payload (after msg_id) in the file, and its length.
  std::vector<std::pair<std::size_t, std::size_t>> records;
};

/// A logged string ('L' or 'C').
struct LogLine {
  std::uint8_t level = 0;
  std::uint64_t timestamp_us = 0;
  std::string text;
};

/// The parsed file; data messages stay in the byte buffer and are decoded on access.
class Log {
 public:
  /// Parse a whole file held in memory. Returns false on the first error (error()).
  bool parse(std::vector<std::uint8_t> bytes) {
    bytes_ = std::move(bytes);
    formats_.clear();
    subscriptions_.clear();
    by_id_.clear();
    info_.clear();
    parameters_.clear();
    lines_.clear();
    error_.clear();
    truncated_ = false;
    dropouts_ = 0;
    dropout_ms_ = 0;
    return parse_all();
  }

  /// Read a file from disk and parse it.
  bool parse_file(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (f == nullptr) {
      error_ = "cannot open '" + path + "'";
      return false;
    }
    std::vector<std::uint8_t> data;
    std::uint8_t chunk[65536];
    std::size_t n = 0;
    while ((n = std::fread(chunk, 1, sizeof chunk, f)) > 0) data.insert(data.end(), chunk, chunk + n);
    const bool read_error = std::ferror(f) != 0;
    std::fclose(f);
    if (read_error) {
      error_ = "read error on '" + path + "'";
      return false;
    }
    return parse(std::move(data));
  }

  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  [[nodiscard]] bool truncated() const noexcept { return truncated_; }
  [[nodiscard]] std::uint8_t version() const noexcept { return version_; }
  [[nodiscard]] std::uint64_t start_time_us() const noexcept { return start_time_us_; }
  [[nodiscard]] const std::map<std::string, Format>& formats() const noexcept { return formats_; }
  [[nodiscard]] const std::vector<Subscription>& subscriptions() const noexcept { return subscriptions_; }
  [[nodiscard]] const std::map<std::string, std::string>& info() const noexcept { return info_; }
  [[nodiscard]] const std::map<std::string, double>& parameters() const noexcept { return parameters_; }
  [[nodiscard]] const std::vector<LogLine>& log_lines() const noexcept { return lines_; }
  [[nodiscard]] std::size_t dropouts() const noexcept { return dropouts_; }
  [[nodiscard]] std::uint64_t dropout_ms() const noexcept { return dropout_ms_; }

  /// The subscription of message `name`, instance `multi_id`; nullptr when not logged.
  [[nodiscard]] const Subscription* find(const std::string& name, std::uint8_t multi_id = 0) const noexcept {
    for (const Subscription& s : subscriptions_) {
      if (s.name == name && s.multi_id == multi_id) return &s;
    }
    return nullptr;
  }

  /// Index of field `path` in the subscription's layout; -1 when absent.
  [[nodiscard]] static long field_index(const Subscription& s, const std::string& path) noexcept {
    for (std::size_t i = 0; i < s.layout.size(); ++i) {
      if (s.layout[i].path == path) return static_cast<long>(i);
    }
    return -1;
  }

  /// Element `element` of field `field` of record `record`, converted to double. Returns
  /// false (value untouched) when an index is out of range or the record is too short.
  bool value(const Subscription& s, std::size_t record, std::size_t field, std::size_t element,
             double& out) const noexcept {
    if (record >= s.records.size() || field >= s.layout.size()) return false;
    const FlatField& f = s.layout[field];
    if (element >= f.count || f.type == BaseType::nested) return false;
    const std::size_t width = base_type_size(f.type);
    const std::size_t at = f.offset + element * width;
    const auto& r = s.records[record];
    if (at + width > r.second) return false;
    out = decode(bytes_.data() + r.first + at, f.type);
    return true;
  }

  /// The record's "timestamp" field [us]; false when the format has none.
  bool timestamp_us(const Subscription& s, std::size_t record, std::uint64_t& out) const noexcept {
    if (s.timestamp_field >= s.layout.size() || record >= s.records.size()) return false;
    const FlatField& f = s.layout[s.timestamp_field];
    if (f.type != BaseType::uint64 || f.offset + 8 > s.records[record].second) return false;
    out = read_u64(bytes_.data() + s.records[record].first + f.offset);
    return true;
  }

 private:
  static constexpr std::size_t kHeaderSize = 16;
  static constexpr std::size_t kMessageHeaderSize = 3;
  static constexpr int kMaxNesting = 16;
  static constexpr std::size_t kMaxLeaves = 4096;

  static std::uint16_t read_u16(const std::uint8_t* p) noexcept {
    return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
  }
  static std::uint32_t read_u32(const std::uint8_t* p) noexcept {
    return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
           (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
  }
  static std::uint64_t read_u64(const std::uint8_t* p) noexcept {
    return static_cast<std::uint64_t>(read_u32(p)) | (static_cast<std::uint64_t>(read_u32(p + 4)) << 32);
  }

  static double decode(const std::uint8_t* p, BaseType t) noexcept {
    switch (t) {
      case BaseType::int8: return static_cast<double>(static_cast<std::int8_t>(p[0]));
      case BaseType::uint8:
      case BaseType::boolean:
      case BaseType::character: return static_cast<double>(p[0]);
      case BaseType::int16: return static_cast<double>(static_cast<std::int16_t>(read_u16(p)));
      case BaseType::uint16: return static_cast<double>(read_u16(p));
      case BaseType::int32: return static_cast<double>(static_cast<std::int32_t>(read_u32(p)));
      case BaseType::uint32: return static_cast<double>(read_u32(p));
      case BaseType::int64: return static_cast<double>(static_cast<std::int64_t>(read_u64(p)));
      case BaseType::uint64: return static_cast<double>(read_u64(p));
      case BaseType::f32: {
        const std::uint32_t bits = read_u32(p);
        float v = 0.0F;
        std::memcpy(&v, &bits, sizeof v);
        return static_cast<double>(v);
      }
      case BaseType::f64: {
        const std::uint64_t bits = read_u64(p);
        double v = 0.0;
        std::memcpy(&v, &bits, sizeof v);
        return v;
      }
      case BaseType::nested: return 0.0;
    }
    return 0.0;
  }

  bool fail(std::size_t offset, const std::string& what) {
    error_ = "byte " + std::to_string(offset) + ": " + what;
    return false;
  }

  static bool base_type_from_name(const std::string& n, BaseType& t) noexcept {
    static const std::pair<const char*, BaseType> table[] = {
        {"int8_t", BaseType::int8},     {"uint8_t", BaseType::uint8},   {"int16_t", BaseType::int16},
        {"uint16_t", BaseType::uint16}, {"int32_t", BaseType::int32},   {"uint32_t", BaseType::uint32},
        {"int64_t", BaseType::int64},   {"uint64_t", BaseType::uint64}, {"float", BaseType::f32},
        {"double", BaseType::f64},      {"bool", BaseType::boolean},    {"char", BaseType::character}};
    for (const auto& e : table) {
      if (n == e.first) {
        t = e.second;
        return true;
      }
    }
    return false;
  }

  static bool valid_name(const std::string& n) noexcept {
    if (n.empty() || n.size() > 255) return false;
    for (char c : n) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                      c == '/' || c == '.';
      if (!ok) return false;
    }
    return true;
  }

  // "name:type field;type field;..." -> Format. Nested types are resolved at 'A' time.
  bool parse_format(std::size_t at, const std::string& text) {
    const std::size_t colon = text.find(':');
    if (colon == std::string::npos) return fail(at, "format without ':'");
    Format f;
    f.name = text.substr(0, colon);
    if (!valid_name(f.name)) return fail(at, "format name '" + f.name + "' is not a valid name");
    std::size_t pos = colon + 1;
    while (pos < text.size()) {
      std::size_t end = text.find(';', pos);
      if (end == std::string::npos) end = text.size();
      const std::string item = text.substr(pos, end - pos);
      pos = end + 1;
      if (item.empty()) continue;
      const std::size_t space = item.find(' ');
      if (space == std::string::npos) return fail(at, "field '" + item + "' of " + f.name + " has no name");
      Field field;
      std::string type = item.substr(0, space);
      field.name = item.substr(space + 1);
      if (!valid_name(field.name)) return fail(at, "bad field name '" + field.name + "' in " + f.name);
      const std::size_t bracket = type.find('[');
      if (bracket != std::string::npos) {
        if (type.back() != ']' || bracket + 2 > type.size() - 1) return fail(at, "bad array type '" + type + "'");
        const std::string digits = type.substr(bracket + 1, type.size() - bracket - 2);
        std::size_t n = 0;
        for (char c : digits) {
          if (c < '0' || c > '9') return fail(at, "bad array length in '" + type + "'");
          n = n * 10u + static_cast<std::size_t>(c - '0');
          if (n > 65535u) return fail(at, "array length too large in '" + type + "'");
        }
        if (n == 0) return fail(at, "zero array length in '" + type + "'");
        field.count = n;
        field.is_array = true;
        type.resize(bracket);
      }
      field.type_name = type;
      if (!base_type_from_name(type, field.type)) {
        if (!valid_name(type)) return fail(at, "bad field type '" + type + "' in " + f.name);
        field.type = BaseType::nested;
      }
      f.fields.push_back(std::move(field));
    }
    if (f.fields.empty()) return fail(at, "format " + f.name + " has no fields");
    formats_[f.name] = std::move(f);
    return true;
  }

  // Flatten format `name` at byte `base` into `out`; false on an unknown nested type,
  // recursion deeper than kMaxNesting or a size above the largest message.
  bool flatten(const std::string& name, const std::string& prefix, std::size_t& offset,
               std::vector<FlatField>& out, int depth, std::string& why) const {
    if (depth > kMaxNesting) {
      why = "nested formats deeper than " + std::to_string(kMaxNesting) + " (recursive?) at " + name;
      return false;
    }
    const auto it = formats_.find(name);
    if (it == formats_.end()) {
      why = "format '" + name + "' is not defined";
      return false;
    }
    for (const Field& f : it->second.fields) {
      const std::string path = prefix.empty() ? f.name : prefix + "." + f.name;
      if (f.type == BaseType::nested) {
        for (std::size_t i = 0; i < f.count; ++i) {
          const std::string p = f.is_array ? path + "[" + std::to_string(i) + "]" : path;
          if (!flatten(f.type_name, p, offset, out, depth + 1, why)) return false;
        }
      } else {
        FlatField leaf;
        leaf.path = path;
        leaf.type = f.type;
        leaf.offset = offset;
        leaf.count = f.count;
        leaf.padding = f.name.compare(0, 8, "_padding") == 0;
        offset += base_type_size(f.type) * f.count;
        out.push_back(std::move(leaf));
      }
      if (offset > 65535u || out.size() > kMaxLeaves) {
        why = "format '" + name + "' is larger than any message";
        return false;
      }
    }
    return true;
  }

  bool parse_all() {
    const std::size_t n = bytes_.size();
    const std::uint8_t* b = bytes_.data();
    static const std::uint8_t magic[7] = {0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35};
    if (n < kHeaderSize) {
      truncated_ = true;
      return fail(0, "file shorter than the 16-byte ULog header");
    }
    if (std::memcmp(b, magic, sizeof magic) != 0) return fail(0, "not a ULog file (bad magic)");
    version_ = b[7];
    start_time_us_ = read_u64(b + 8);
    std::size_t pos = kHeaderSize;
    bool first = true;
    while (pos < n) {
      if (n - pos < kMessageHeaderSize) {
        truncated_ = true;
        return fail(pos, "truncated: file ends inside a message header");
      }
      const std::size_t size = read_u16(b + pos);
      const char type = static_cast<char>(b[pos + 2]);
      const std::size_t at = pos + kMessageHeaderSize;
      if (n - at < size) {
        truncated_ = true;
        return fail(pos, std::string("truncated: message '") + printable(type) + "' of " + std::to_string(size) +
                             " bytes, " + std::to_string(n - at) + " left in the file");
      }
      if (!parse_message(type, at, size, first)) return false;
      first = false;
      pos = at + size;
    }
    return true;
  }

  static std::string printable(char c) {
    if (c >= 32 && c < 127) return std::string(1, c);
    return "0x" + std::to_string(static_cast<unsigned>(static_cast<unsigned char>(c)));
  }

  bool parse_message(char type, std::size_t at, std::size_t size, bool first) {
    const std::uint8_t* p = bytes_.data() + at;
    switch (type) {
      case 'B': {
        if (!first) return fail(at, "flag bits message not directly after the header");
        if (size < 40) return fail(at, "flag bits message shorter than 40 bytes");
        // incompat_flags[0] bit 0: data appended at appended_offsets (read in sequence here).
        if ((p[8] & 0xFEu) != 0u) return fail(at, "incompatible flag bits set that this reader does not implement");
        for (std::size_t i = 9; i < 16; ++i) {
          if (p[i] != 0u) return fail(at, "incompatible flag bits set that this reader does not implement");
        }
        return true;
      }
      case 'F': return parse_format(at, std::string(reinterpret_cast<const char*>(p), size));
      case 'I':
      case 'P':
      case 'Q':
      case 'M': {
        std::size_t skip = 0;
        if (type == 'M' || type == 'Q') skip = 1;  // is_continued / default_types
        if (size < skip + 1) return fail(at, "key/value message too short");
        const std::size_t key_len = p[skip];
        if (size < skip + 1 + key_len) return fail(at, "key longer than its message");
        const std::string key(reinterpret_cast<const char*>(p + skip + 1), key_len);
        const std::size_t space = key.find(' ');
        if (space == std::string::npos) return fail(at, "key '" + key + "' without a type");
        const std::string name = key.substr(space + 1);
        const std::uint8_t* value = p + skip + 1 + key_len;
        const std::size_t value_len = size - skip - 1 - key_len;
        if (type == 'P') {
          const std::string t = key.substr(0, space);
          if (t == "float" && value_len >= 4) {
            parameters_[name] = decode(value, BaseType::f32);
          } else if (t == "int32_t" && value_len >= 4) {
            parameters_[name] = decode(value, BaseType::int32);
          }
        } else if (type == 'I') {
          info_[name] = std::string(reinterpret_cast<const char*>(value), value_len);
        } else if (type == 'M') {
          std::string& v = info_[name];
          if (p[0] == 0u) v.clear();
          v.append(reinterpret_cast<const char*>(value), value_len);
        }
        return true;
      }
      case 'A': {
        if (size < 4) return fail(at, "add-logged message shorter than 4 bytes");
        Subscription s;
        s.multi_id = p[0];
        s.msg_id = read_u16(p + 1);
        s.name = std::string(reinterpret_cast<const char*>(p + 3), size - 3);
        std::string why;
        std::size_t offset = 0;
        if (!flatten(s.name, "", offset, s.layout, 0, why)) return fail(at, "add-logged '" + s.name + "': " + why);
        s.size = offset;
        s.required_size = offset;
        if (!s.layout.empty() && s.layout.back().padding) s.required_size = s.layout.back().offset;
        for (std::size_t i = 0; i < s.layout.size(); ++i) {
          if (s.layout[i].path == "timestamp") s.timestamp_field = i;
        }
        const auto existing = by_id_.find(s.msg_id);
        if (existing != by_id_.end()) return fail(at, "msg_id " + std::to_string(s.msg_id) + " added twice");
        by_id_[s.msg_id] = subscriptions_.size();
        subscriptions_.push_back(std::move(s));
        return true;
      }
      case 'R': {
        if (size < 2) return fail(at, "remove-logged message shorter than 2 bytes");
        by_id_.erase(read_u16(p));
        return true;
      }
      case 'D': {
        if (size < 2) return fail(at, "data message shorter than 2 bytes");
        const std::uint16_t id = read_u16(p);
        const auto it = by_id_.find(id);
        if (it == by_id_.end()) return fail(at, "data for msg_id " + std::to_string(id) + " that was never added");
        Subscription& s = subscriptions_[it->second];
        if (size - 2 < s.required_size) {
          return fail(at, "data for '" + s.name + "' has " + std::to_string(size - 2) + " bytes, its format " +
                              std::to_string(s.required_size));
        }
        s.records.emplace_back(at + 2, size - 2);
        return true;
      }
      case 'L':
      case 'C': {
        const std::size_t head = type == 'L' ? 9 : 11;
        if (size < head) return fail(at, "logging message too short");
        LogLine l;
        l.level = p[0];
        l.timestamp_us = read_u64(p + (type == 'L' ? 1 : 3));
        l.text.assign(reinterpret_cast<const char*>(p + head), size - head);
        lines_.push_back(std::move(l));
        return true;
      }
      case 'S': {
        static const std::uint8_t sync[8] = {0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12};
        if (size < 8 || std::memcmp(p, sync, 8) != 0) return fail(at, "sync message with a wrong magic");
        return true;
      }
      case 'O': {
        if (size < 2) return fail(at, "dropout message shorter than 2 bytes");
        ++dropouts_;
        dropout_ms_ += read_u16(p);
        return true;
      }
      default: return true;  // unknown types are skipped by size (forward compatibility)
    }
  }

  std::vector<std::uint8_t> bytes_;
  std::map<std::string, Format> formats_;
  std::vector<Subscription> subscriptions_;
  std::map<std::uint16_t, std::size_t> by_id_;
  std::map<std::string, std::string> info_;
  std::map<std::string, double> parameters_;
  std::vector<LogLine> lines_;
  std::string error_;
  bool truncated_ = false;
  std::uint8_t version_ = 0;
  std::uint64_t start_time_us_ = 0;
  std::size_t dropouts_ = 0;
  std::uint64_t dropout_ms_ = 0;
};

}  // namespace quadftc::tools::ulog
