# The bulk fast path of the CPU step (engine/lbm/step_bulk.c) is byte-identical to the generic path.
msc_test(NAME unit_lbm_bulk_identity LABELS unit SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_bulk_identity.c TIMEOUT 300)
# The link force (docs/model.md 3.1) through the bulk fast path is byte-identical to the generic path.
msc_test(NAME unit_lbm_bulk_link LABELS unit SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_bulk_link.c TIMEOUT 300)
