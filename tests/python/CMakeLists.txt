# embert_client (python/): installed with pip into a fresh venv, then driven against the real
# embertd and embert-sim (which renders).
if(NOT EMBERT_WITH_RENDERING)
  return()
endif()
embert_add_python_test(embert_python_client tests/python/embert_client_test.py)
set_tests_properties(embert_python_client PROPERTIES TIMEOUT 300)
