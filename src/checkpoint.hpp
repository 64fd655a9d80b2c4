// Checkpoints: the whole state of a System as bytes, and back, bit for bit.
//
// Layout: "GRANSAVE", a uint32 byte-order tag, a uint32 format version, a uint64 payload
// size, the payload, and a uint64 FNV-1a checksum of the payload. Values are stored in
// the writer's byte order; the tag tells a reader of the other order to refuse the file.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

namespace gran {

class System;

// The checkpoint of sys.
std::string save_checkpoint(const System &sys);
// A System from a checkpoint; throws GRAN_ERR_FORMAT saying what is wrong with it.
std::unique_ptr<System> load_checkpoint(const unsigned char *bytes, size_t size);

} // namespace gran
