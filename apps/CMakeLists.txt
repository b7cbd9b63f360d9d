add_executable(bimloc main.cpp cli_util.cpp cmd_info.cpp cmd_sample.cpp)
target_link_libraries(bimloc PRIVATE bimloc::viewer bimloc::model nlohmann_json::nlohmann_json CLI11::CLI11)
bimloc_target_defaults(bimloc)
install(TARGETS bimloc EXPORT bimlocTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(BIMLOC_BUILD_TESTS)
  # CLI behaviour as a user sees it: exit codes, --json, messages. Driven by a small shell script.
  add_test(NAME apps/cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/cli_test.sh $<TARGET_FILE:bimloc>
           ${PROJECT_SOURCE_DIR} ${BIMLOC_SHARED_DATA_DIR})
endif()
