# vortexd_session: sessions over the panel engine (no gRPC): creation from specs, state updates,
# idempotent steps, checkpoints, limits; the durable store (SQLite, WAL) and its record format.
# Errors carry a status code that the daemon maps to gRPC.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/session.cpp)
  find_package(SQLite3 REQUIRED)
  find_package(spdlog REQUIRED)
  add_library(vortexd_session session.cpp session_manager.cpp record.cpp store.cpp wal_check.cpp)
  add_library(vortexd::session ALIAS vortexd_session)
  target_include_directories(vortexd_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(vortexd_session PUBLIC vortexd::panel PRIVATE SQLite::SQLite3 spdlog::spdlog)
endif()
