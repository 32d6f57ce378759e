# hw: instrument devices (scripted, replay, OpenIGTLink, Xitact) and the recording format.
# libsodium: the recordings' HMAC-SHA-256 signatures and the installation's key (recording_key.hpp).
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
lapknot_library(hw PUBLIC_DEPS lapknot::common Eigen3::Eigen
                PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads PkgConfig::SODIUM)

# The Xitact IHP driver needs the vendor SDK, which is not public. With LAPKNOT_WITH_XITACT=ON and
# the SDK found under XITACT_SDK_DIR the driver is compiled in; otherwise `xitact:N` reports that
# this build has no SDK. Nothing else depends on it.
if(LAPKNOT_WITH_XITACT)
  set(XITACT_SDK_DIR "" CACHE PATH "Root of the Xitact IHP SDK (with include/ and lib/)")
  set(XITACT_HEADER_NAME "xitact.h" CACHE STRING "The SDK header that declares xiTrocar*")
  find_path(XITACT_INCLUDE_DIR NAMES ${XITACT_HEADER_NAME} HINTS ${XITACT_SDK_DIR} PATH_SUFFIXES include inc)
  find_library(XITACT_LIBRARY NAMES xitact xiTrocar XiTrocarInterface HINTS ${XITACT_SDK_DIR} PATH_SUFFIXES lib lib64)
  if(XITACT_INCLUDE_DIR AND XITACT_LIBRARY)
    message(STATUS "Xitact SDK: ${XITACT_INCLUDE_DIR}/${XITACT_HEADER_NAME}, ${XITACT_LIBRARY}")
    target_compile_definitions(lapknot_hw PRIVATE LAPKNOT_HAVE_XITACT_SDK=1
                                                  LAPKNOT_XITACT_HEADER="${XITACT_HEADER_NAME}")
    target_include_directories(lapknot_hw PRIVATE ${XITACT_INCLUDE_DIR})
    target_link_libraries(lapknot_hw PRIVATE ${XITACT_LIBRARY})
  else()
    message(WARNING "LAPKNOT_WITH_XITACT=ON but the Xitact SDK was not found (XITACT_SDK_DIR='${XITACT_SDK_DIR}', "
                    "header ${XITACT_HEADER_NAME}); building without the driver")
  endif()
endif()
