// RAII write transaction on a Database: BEGIN IMMEDIATE (takes the write lock at once, waiting
// up to the busy timeout), rolled back by the destructor unless commit() was called. A
// Transaction opened while another is open on the same Database is a SAVEPOINT inside it, so
// the Database's own writes join a caller's transaction. Destroy in reverse order of creation.
#pragma once

namespace segwave::db {

class Database;

class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit();  // throws DatabaseError; after it the destructor does nothing

 private:
  Database& db_;
  int depth_;     // 0 = outermost (BEGIN IMMEDIATE), > 0 = savepoint sp<depth>
  bool open_ = true;
};

}  // namespace segwave::db
