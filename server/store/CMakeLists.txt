# store: the session catalog in SQLite (docs/architecture.md §11).
find_package(SQLite3 REQUIRED)
add_library(semap_store catalog.cpp)
target_link_libraries(semap_store PUBLIC semap_core nlohmann_json::nlohmann_json PRIVATE SQLite::SQLite3)
semap_target_defaults(semap_store)
