embert_add_python_test(train.reference tests/train/test_reference.py)
embert_add_python_test(train.vocab tests/train/test_vocab.py)
# the export check runs the C++ parity harness (tests/model): embert_model_folder_tests
embert_add_python_test(train.trainer tests/train/test_trainer.py)
embert_add_python_test(train.soup tests/train/test_soup.py)
embert_add_python_test(train.quantize tests/train/test_quantize.py)
embert_add_python_test(train.distributed tests/train/test_distributed.py)
