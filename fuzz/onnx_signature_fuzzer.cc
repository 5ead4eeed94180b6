// The ONNX signature reader (ReadOnnxSignature), a hand-written protobuf wire-format parser that
// runs on every model file before OpenCV sees it.
#include "fuzz_target.h"
#include "vikd/learning/onnx_signature.h"

VIKD_FUZZ_TARGET(onnx_signature) {
  const std::string path = vikd::fuzz::WriteInput(data, size, "model.onnx");
  vikd::fuzz::RunReader("onnx_signature", [&] {
    const vikd::OnnxSignature signature = vikd::ReadOnnxSignature(path);
    for (const vikd::OnnxTensorInfo& t : signature.inputs) vikd::ShapeToString(t.shape);
    for (const vikd::OnnxTensorInfo& t : signature.outputs) vikd::ShapeToString(t.shape);
  });
  return 0;
}
