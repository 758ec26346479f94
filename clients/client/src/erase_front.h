// EraseFront: drops the first `count` elements of a packed repeated field (all of them if it
// has fewer). For trimming the part of a batch or an Outputs message already handled.
#ifndef HOTFIRE_CLIENTS_CLIENT_SRC_ERASE_FRONT_H_
#define HOTFIRE_CLIENTS_CLIENT_SRC_ERASE_FRONT_H_

#include <algorithm>
#include <cstdint>

#include "google/protobuf/repeated_field.h"

namespace hotfire::client {

template <typename T>
void EraseFront(google::protobuf::RepeatedField<T>* field, int64_t count) {
  const int n = static_cast<int>(std::min<int64_t>(count, field->size()));
  if (n <= 0) return;
  google::protobuf::RepeatedField<T> rest(field->begin() + n, field->end());
  field->Swap(&rest);
}

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENTS_CLIENT_SRC_ERASE_FRONT_H_
