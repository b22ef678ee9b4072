add_library(segwave_db
  analysis.cpp
  database.cpp
  format.cpp
  records.cpp
  transaction.cpp
)
target_include_directories(segwave_db PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segwave_db PUBLIC segwave_engine)
# sqlite3.h stays inside database.cpp: linked privately, its headers not exported.
target_link_libraries(segwave_db PRIVATE SQLite::SQLite3)
