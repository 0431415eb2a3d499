embert_add_python_test(train.reference tests/train/test_reference.py)
