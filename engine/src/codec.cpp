// Out-of-line part of the checkpoint codec (codec.hpp): appending bytes to the writer.
// Out of line because g++ 12 inlined it with false -Wstringop-overflow warnings.
#include "granular/engine/codec.hpp"

namespace granular::engine {

void ByteWriter::raw(const void* p, std::size_t n) {
  const auto* b = static_cast<const std::uint8_t*>(p);
  buf_.insert(buf_.end(), b, b + n);
}

}  // namespace granular::engine
