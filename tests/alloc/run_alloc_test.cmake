# Runs terraind_alloc_test with the shipped model, or with one trained now by `terraind train`
# on a SemanticKITTI scan when the repository has no model yet.
file(MAKE_DIRECTORY ${WORK_DIR})
set(model ${SOURCE_DIR}/config/models/hdl64e-semantickitti.yaml)
if(NOT EXISTS ${model})
  set(model ${WORK_DIR}/model.yaml)
  execute_process(
    COMMAND ${TERRAIND} train --config ${SOURCE_DIR}/config/examples/hdl64e-kitti.yaml
            --set model.path= --label-map ${SOURCE_DIR}/config/labels/semantickitti.yaml
            --scan ${DATA_DIR}/semantickitti/sequences/00/velodyne/000000.bin
            --labels ${DATA_DIR}/semantickitti/sequences/00/labels/000000.label --out ${model}
    RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "training a model for the allocation test failed")
  endif()
endif()
execute_process(COMMAND ${ALLOC_TEST} ${model} ${WORK_DIR} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "terraind_alloc_test failed (${rc})")
endif()
