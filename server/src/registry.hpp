#pragma once
// Simulations by id. A place is reserved (a Slot) before a simulation is built, so that the limit
// holds while several are built at once; the Slot's owner either commits it (the simulation is
// registered) or lets it go, and its destructor gives the place back. No path releases by hand.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace twomr::server {

class SimActor;

class Registry {
 public:
  explicit Registry(std::size_t max_simulations) : max_(max_simulations) {}
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;

  class Slot {
   public:
    Slot(Slot&& other) noexcept;
    Slot& operator=(Slot&& other) noexcept;
    ~Slot();  // gives the place back unless committed
    const std::string& id() const { return id_; }
    // Registers the simulation under id() in this place. Once only; the Slot is then spent.
    void commit(std::shared_ptr<SimActor> actor);

   private:
    friend class Registry;
    Slot(Registry* registry, std::string id) : registry_(registry), id_(std::move(id)) {}
    void release();
    Registry* registry_;  // null once committed, released or moved from
    std::string id_;
  };

  // A fresh id with a place held for it, or nullopt when max_simulations are alive or reserved.
  std::optional<Slot> reserve();
  // A place under a given id (a simulation restored from the state directory), or nullopt when
  // the id is taken or no place is left; fresh ids are counted on past it from then on.
  std::optional<Slot> reserve_named(const std::string& id);
  // Fresh ids are counted on past this one (a log that could not be restored keeps its name).
  void skip_id(const std::string& id);
  void remove(const std::string& id);  // frees the place
  std::shared_ptr<SimActor> find(const std::string& id) const;
  std::vector<std::shared_ptr<SimActor>> all() const;
  std::size_t size() const;  // registered (reservations not included)
  std::size_t robots() const;

 private:
  const std::size_t max_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<SimActor>> entries_;
  std::size_t reserved_ = 0;
  std::uint64_t next_id_ = 1;
};

}  // namespace twomr::server
