// Reads the declared inputs and outputs of an ONNX model file (names, element types, shapes).
//
// OpenCV 4.6's dnn module does not report the declared input shape of a network with a dynamic
// batch dimension, and a fully convolutional network with global pooling runs on inputs of any
// length, so a model trained on 200-sample windows would silently accept 400 samples. The
// DisplacementNetwork therefore checks the signature declared in the file. This is a minimal
// reader of the protobuf wire format for ModelProto.graph.{input,output,initializer}; it does not
// depend on the onnx or protobuf libraries.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vikd {

/// One graph input or output as declared in the ONNX file.
struct OnnxTensorInfo {
  std::string name;
  int elem_type = 0;  // onnx.TensorProto.DataType: 1 = FLOAT
  /// Dimension sizes; -1 for a symbolic (dim_param) or unknown dimension.
  std::vector<int64_t> shape;
};

struct OnnxSignature {
  std::vector<OnnxTensorInfo> inputs;  // graph inputs that are not initializers
  std::vector<OnnxTensorInfo> outputs;
  /// The input or output named `name`, or nullptr.
  const OnnxTensorInfo* FindInput(const std::string& name) const;
  const OnnxTensorInfo* FindOutput(const std::string& name) const;
};

/// Shape as text, "[N,6,400]" style ("?" for a symbolic dimension).
std::string ShapeToString(const std::vector<int64_t>& shape);

/// Parses `path`. Throws InputError naming the file when it is missing, unreadable or not a
/// well-formed ONNX ModelProto with a graph.
OnnxSignature ReadOnnxSignature(const std::string& path);

}  // namespace vikd
