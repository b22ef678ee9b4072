#include "transaction.h"

#include <string>

#include "database.h"

namespace segwave::db {

Transaction::Transaction(Database& db) : db_(db), depth_(db.transaction_depth_) {
  if (depth_ == 0) {
    db_.exec("BEGIN IMMEDIATE");
  } else {
    db_.exec(("SAVEPOINT sp" + std::to_string(depth_)).c_str());
  }
  ++db_.transaction_depth_;
}

void Transaction::commit() {
  if (!open_) throw DatabaseError("transaction committed twice");
  if (db_.transaction_depth_ != depth_ + 1) throw DatabaseError("transaction committed out of order");
  db_.exec(depth_ == 0 ? "COMMIT" : ("RELEASE sp" + std::to_string(depth_)).c_str());
  open_ = false;
  --db_.transaction_depth_;
}

Transaction::~Transaction() {
  if (!open_) return;
  // Never throws: a failed rollback (connection gone) leaves SQLite's own automatic rollback.
  try {
    if (depth_ == 0) {
      db_.exec("ROLLBACK");
    } else {
      const std::string sp = "sp" + std::to_string(depth_);
      db_.exec(("ROLLBACK TO " + sp).c_str());
      db_.exec(("RELEASE " + sp).c_str());
    }
  } catch (...) {
  }
  --db_.transaction_depth_;
}

}  // namespace segwave::db
