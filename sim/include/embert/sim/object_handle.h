// The stable handle of an object in a World: 1 + its index in creation order.
// Handles are never reused within a world (a sliced whole keeps its handle,
// marked removed), so a handle stays valid across reallocation. 0 = no object.
#ifndef EMBERT_SIM_OBJECT_HANDLE_H_
#define EMBERT_SIM_OBJECT_HANDLE_H_

#include <cstdint>

namespace embert::sim {

using ObjectHandle = uint32_t;
inline constexpr ObjectHandle kNoObject = 0;

}  // namespace embert::sim

#endif  // EMBERT_SIM_OBJECT_HANDLE_H_
