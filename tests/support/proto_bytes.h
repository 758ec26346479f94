// Protobuf's deterministic serialisation (map entries in key order), to compare two messages
// byte for byte in tests.
#ifndef HOTFIRE_TESTS_SUPPORT_PROTO_BYTES_H_
#define HOTFIRE_TESTS_SUPPORT_PROTO_BYTES_H_

#include <string>

#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "google/protobuf/message_lite.h"

namespace hotfire::testing {

inline std::string DeterministicBytes(const google::protobuf::MessageLite& message) {
  std::string bytes;
  {
    google::protobuf::io::StringOutputStream out(&bytes);
    google::protobuf::io::CodedOutputStream coded(&out);  // flushed when it goes
    coded.SetSerializationDeterministic(true);
    message.SerializeToCodedStream(&coded);
  }
  return bytes;
}

}  // namespace hotfire::testing

#endif  // HOTFIRE_TESTS_SUPPORT_PROTO_BYTES_H_
