# Robot images: `endless pack` / `endless inspect`, the C parser against the host maps, the
# --c-array source built by the C compiler (so the test knows the compiler and the libraries).
# (tests/common/test_image.c is the parser's own CMocka test.)
endless_analysis_test(test_pack image)
set(ENDLESS_IMAGE_TEST_CFLAGS "")
if(ENDLESS_SANITIZE)
  set(ENDLESS_IMAGE_TEST_CFLAGS "-fsanitize=address,undefined")
endif()
target_compile_definitions(test_pack PRIVATE
  ENDLESS_C_COMPILER="${CMAKE_C_COMPILER} ${ENDLESS_IMAGE_TEST_CFLAGS}"
  ENDLESS_INCLUDE_DIR="${PROJECT_SOURCE_DIR}/common/include"
  ENDLESS_IMAGE_LIB="$<TARGET_FILE:endless_image>"
  ENDLESS_CORE_F64_LIB="$<TARGET_FILE:endless_core_f64>"
  ENDLESS_BASE_LIB="$<TARGET_FILE:endless_base>")
