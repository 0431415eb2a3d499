// Test helper: one Renderer (EGL context, class meshes) for every test of the
// binary, created on first use; a failed creation fails that test.
#ifndef EMBERT_TESTS_RENDER_SHARED_RENDERER_H_
#define EMBERT_TESTS_RENDER_SHARED_RENDERER_H_

#include <memory>

#include "absl/status/statusor.h"
#include "embert/sim/render/renderer.h"
#include "gtest/gtest.h"

namespace embert::sim::render {

inline Renderer& SharedRenderer() {
  static Renderer* renderer = [] {
    absl::StatusOr<std::unique_ptr<Renderer>> r = Renderer::Create(RendererOptions{});
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? r->release() : nullptr;
  }();
  return *renderer;
}

}  // namespace embert::sim::render

#endif  // EMBERT_TESTS_RENDER_SHARED_RENDERER_H_
