#include "vikd/learning/onnx_signature.h"

#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "vikd/core/error.h"

namespace vikd {
namespace {

// Protobuf wire types.
constexpr int kVarint = 0;
constexpr int kFixed64 = 1;
constexpr int kLengthDelimited = 2;
constexpr int kFixed32 = 5;

// A view on a byte range of the file with a cursor. Every read is bounds checked; a malformed
// message throws InputError through Fail().
class WireReader {
 public:
  WireReader(const std::string* file, const char* begin, const char* end)
      : file_(file), pos_(begin), end_(end) {}

  bool AtEnd() const { return pos_ >= end_; }

  uint64_t ReadVarint() {
    uint64_t value = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (pos_ >= end_) Fail("truncated varint");
      const auto byte = static_cast<uint8_t>(*pos_++);
      value |= static_cast<uint64_t>(byte & 0x7f) << shift;
      if ((byte & 0x80) == 0) return value;
    }
    Fail("varint longer than 10 bytes");
    return 0;
  }

  // Reads a field key; returns false at the end of the message.
  bool ReadKey(int* field, int* wire_type) {
    if (AtEnd()) return false;
    const uint64_t key = ReadVarint();
    *field = static_cast<int>(key >> 3);
    *wire_type = static_cast<int>(key & 7);
    return true;
  }

  WireReader ReadSubmessage() {
    const uint64_t length = ReadVarint();
    if (length > static_cast<uint64_t>(end_ - pos_)) Fail("length-delimited field past the end");
    WireReader sub(file_, pos_, pos_ + length);
    pos_ += length;
    return sub;
  }

  std::string ReadString() {
    WireReader sub = ReadSubmessage();
    return std::string(sub.pos_, sub.end_);
  }

  void Skip(int wire_type) {
    switch (wire_type) {
      case kVarint:
        ReadVarint();
        return;
      case kFixed64:
        Advance(8);
        return;
      case kLengthDelimited:
        ReadSubmessage();
        return;
      case kFixed32:
        Advance(4);
        return;
      default:
        Fail("unsupported protobuf wire type " + std::to_string(wire_type));
    }
  }

  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(*file_, 0, "", "not a valid ONNX model (" + what + ")");
  }

 private:
  void Advance(size_t n) {
    if (n > static_cast<size_t>(end_ - pos_)) Fail("fixed-size field past the end");
    pos_ += n;
  }

  const std::string* file_;
  const char* pos_;
  const char* end_;
};

// TensorShapeProto.Dimension: dim_value = 1 (int64), dim_param = 2 (string).
int64_t ParseDimension(WireReader r) {
  int64_t value = -1;
  int field, type;
  while (r.ReadKey(&field, &type)) {
    if (field == 1 && type == kVarint) {
      value = static_cast<int64_t>(r.ReadVarint());
    } else if (field == 2 && type == kLengthDelimited) {
      r.ReadString();
      value = -1;
    } else {
      r.Skip(type);
    }
  }
  return value;
}

// TypeProto: tensor_type = 1 → Tensor: elem_type = 1, shape = 2 → TensorShapeProto: dim = 1.
void ParseType(WireReader r, OnnxTensorInfo* info) {
  int field, type;
  while (r.ReadKey(&field, &type)) {
    if (field != 1 || type != kLengthDelimited) {
      r.Skip(type);
      continue;
    }
    WireReader tensor = r.ReadSubmessage();
    int tf, tt;
    while (tensor.ReadKey(&tf, &tt)) {
      if (tf == 1 && tt == kVarint) {
        info->elem_type = static_cast<int>(tensor.ReadVarint());
      } else if (tf == 2 && tt == kLengthDelimited) {
        WireReader shape = tensor.ReadSubmessage();
        int sf, st;
        while (shape.ReadKey(&sf, &st)) {
          if (sf == 1 && st == kLengthDelimited) {
            info->shape.push_back(ParseDimension(shape.ReadSubmessage()));
          } else {
            shape.Skip(st);
          }
        }
      } else {
        tensor.Skip(tt);
      }
    }
  }
}

// ValueInfoProto: name = 1, type = 2.
OnnxTensorInfo ParseValueInfo(WireReader r) {
  OnnxTensorInfo info;
  int field, type;
  while (r.ReadKey(&field, &type)) {
    if (field == 1 && type == kLengthDelimited) {
      info.name = r.ReadString();
    } else if (field == 2 && type == kLengthDelimited) {
      ParseType(r.ReadSubmessage(), &info);
    } else {
      r.Skip(type);
    }
  }
  return info;
}

// TensorProto: name = 8.
std::string ParseInitializerName(WireReader r) {
  std::string name;
  int field, type;
  while (r.ReadKey(&field, &type)) {
    if (field == 8 && type == kLengthDelimited) {
      name = r.ReadString();
    } else {
      r.Skip(type);
    }
  }
  return name;
}

}  // namespace

const OnnxTensorInfo* OnnxSignature::FindInput(const std::string& name) const {
  for (const auto& t : inputs) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

const OnnxTensorInfo* OnnxSignature::FindOutput(const std::string& name) const {
  for (const auto& t : outputs) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

std::string ShapeToString(const std::vector<int64_t>& shape) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) s << ",";
    if (shape[i] < 0) {
      s << "?";
    } else {
      s << shape[i];
    }
  }
  s << "]";
  return s.str();
}

OnnxSignature ReadOnnxSignature(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the ONNX model file");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) throw InputError(path, 0, "", "the ONNX model file is empty");

  WireReader model(&path, bytes.data(), bytes.data() + bytes.size());
  OnnxSignature signature;
  std::vector<OnnxTensorInfo> declared_inputs;
  std::set<std::string> initializers;
  bool has_graph = false;
  int field, type;
  while (model.ReadKey(&field, &type)) {
    if (field != 7 || type != kLengthDelimited) {  // ModelProto.graph = 7
      model.Skip(type);
      continue;
    }
    has_graph = true;
    WireReader graph = model.ReadSubmessage();
    int gf, gt;
    while (graph.ReadKey(&gf, &gt)) {
      if (gt != kLengthDelimited) {
        graph.Skip(gt);
      } else if (gf == 5) {  // initializer
        initializers.insert(ParseInitializerName(graph.ReadSubmessage()));
      } else if (gf == 11) {  // input
        declared_inputs.push_back(ParseValueInfo(graph.ReadSubmessage()));
      } else if (gf == 12) {  // output
        signature.outputs.push_back(ParseValueInfo(graph.ReadSubmessage()));
      } else {
        graph.Skip(gt);
      }
    }
  }
  if (!has_graph) throw InputError(path, 0, "", "not a valid ONNX model (no graph)");
  for (auto& t : declared_inputs) {
    if (initializers.count(t.name) == 0) signature.inputs.push_back(std::move(t));
  }
  return signature;
}

}  // namespace vikd
