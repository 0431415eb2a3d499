# The install rules, the .deb, the systemd units and the container images (deploy/,
# cmake/EmbertPackaging.cmake) with the real tools: cmake --install, cpack, dpkg,
# systemd-analyze, systemd-sysusers, podman. None rebuilds the project: they pack and
# install what is built. SKIP (77) only where a tool is missing.
if(NOT EMBERT_WITH_RENDERING)
  return()
endif()
embert_add_python_test(embert_deploy_units tests/deploy/units_test.py)
embert_add_python_test(embert_deploy_package tests/deploy/package_test.py)
embert_add_python_test(embert_deploy_container tests/deploy/container_test.py)
set_tests_properties(embert_deploy_units embert_deploy_package embert_deploy_container
                     PROPERTIES SKIP_RETURN_CODE 77)
set_tests_properties(embert_deploy_package PROPERTIES TIMEOUT 300)
set_tests_properties(embert_deploy_units PROPERTIES TIMEOUT 120)
# 1.5 min with the base image and the dependencies' layer in place, 7 min without them
# (mmdebstrap, then apt in the build; 2 loaded vCPUs): labelled, but CI runs it
set_tests_properties(embert_deploy_container PROPERTIES TIMEOUT 1500 LABELS "container;slow")
