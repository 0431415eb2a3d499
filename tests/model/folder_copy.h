// A gtest fixture holding its own copy of a model folder, which a test may rewrite: the
// loader refusal tests of model_folder_test.cc and int8_model_test.cc.
#ifndef EMBERT_TESTS_MODEL_FOLDER_COPY_H_
#define EMBERT_TESTS_MODEL_FOLDER_COPY_H_

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>
#include <utility>

#include "embert/model/safetensors.h"

namespace embert::model {

class FolderCopyTest : public ::testing::Test {
 protected:
  // Copies config.json, model.safetensors and vocab.txt of `src` into a fresh
  // TempDir()/<prefix><test name> (dir_) and opens the copy's weights (original_).
  void CopyFolder(const std::string& src, const std::string& prefix) {
    namespace fs = std::filesystem;
    dir_ =
        ::testing::TempDir() + "/" + prefix + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const char* f : {"config.json", "model.safetensors", "vocab.txt"})
      fs::copy_file(src + "/" + f, dir_ + "/" + f);
    auto f = SafetensorsFile::Open(dir_ + "/model.safetensors");
    ASSERT_TRUE(f.ok()) << f.status();
    original_ = std::move(*f);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // rewrites the weights with `edit` applied to a writer holding every tensor but `skip`
  template <typename F>
  void Rewrite(const std::string& skip, F&& edit) {
    SafetensorsWriter w;
    for (const TensorInfo& t : original_->tensors()) {
      if (t.name == skip) continue;
      w.AddRaw(t.name, t.dtype, t.shape, std::string(reinterpret_cast<const char*>(t.data), t.end - t.begin));
    }
    edit(w);
    ASSERT_TRUE(w.Write(dir_ + "/model.safetensors").ok());
  }

  std::string dir_;
  std::unique_ptr<SafetensorsFile> original_;
};

}  // namespace embert::model

#endif  // EMBERT_TESTS_MODEL_FOLDER_COPY_H_
