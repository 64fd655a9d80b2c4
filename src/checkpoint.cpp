#include "checkpoint.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#include "error.hpp"
#include "system.hpp"

namespace gran {

namespace {

constexpr char kMagic[8] = {'G', 'R', 'A', 'N', 'S', 'A', 'V', 'E'};
constexpr uint32_t kByteOrder = 0x01020304;
constexpr uint32_t kFormat = 1;
constexpr size_t kHeader = sizeof kMagic + 4 + 4 + 8;

uint64_t fnv1a(const unsigned char *bytes, size_t n) {
    uint64_t h = 1469598103934665603ULL;
    for (size_t k = 0; k < n; ++k) h = (h ^ bytes[k]) * 1099511628211ULL;
    return h;
}

// Appends values, as they are in memory.
class Writer {
public:
    std::string bytes;
    template <class T> void operator()(const T &value, const char *) {
        static_assert(std::is_trivially_copyable<T>::value, "plain values only");
        bytes.append(reinterpret_cast<const char *>(&value), sizeof value);
    }
    template <class T, class A> void operator()(const std::vector<T, A> &values, const char *name) {
        (*this)(static_cast<uint64_t>(values.size()), name);
        if (!values.empty())
            bytes.append(reinterpret_cast<const char *>(values.data()), values.size() * sizeof(T));
    }
    void operator()(const bool &flag, const char *name) { (*this)(static_cast<uint8_t>(flag), name); }
};

// Reads them back, refusing to read past the end or to allocate more than is there.
class Reader {
public:
    Reader(const unsigned char *at, const unsigned char *end) : at_(at), end_(end) {}
    template <class T> void operator()(T &value, const char *name) {
        static_assert(std::is_trivially_copyable<T>::value, "plain values only");
        take(&value, sizeof value, name);
    }
    template <class T, class A> void operator()(std::vector<T, A> &values, const char *name) {
        uint64_t n;
        (*this)(n, name);
        if (n > static_cast<uint64_t>(end_ - at_) / sizeof(T))
            fail(GRAN_ERR_FORMAT, std::string("the checkpoint is corrupt: ") + name + " claims " +
                                      std::to_string(n) + " values, more than the file holds");
        values.resize(static_cast<size_t>(n));
        if (n) take(values.data(), values.size() * sizeof(T), name);
    }
    void operator()(bool &flag, const char *name) {
        uint8_t byte;
        (*this)(byte, name);
        if (byte > 1) fail(GRAN_ERR_FORMAT, std::string("the checkpoint is corrupt: ") + name + " is not 0 or 1");
        flag = byte != 0;
    }
    bool done() const { return at_ == end_; }

private:
    void take(void *out, size_t n, const char *name) {
        if (n > static_cast<size_t>(end_ - at_))
            fail(GRAN_ERR_FORMAT, std::string("the checkpoint is truncated: it ends inside ") + name);
        std::memcpy(out, at_, n);
        at_ += n;
    }
    const unsigned char *at_, *end_;
};

} // namespace

// One function per type serves both directions: the Writer reads the fields, the
// Reader fills them. (Saving passes a const System through const_cast; the Writer
// never changes what it is given.)
template <class A> void transfer(A &a, ContactLaw &law) {
    a(law.model, "model");
    a(law.kn, "kn");
    a(law.gamma_n, "gamma_n");
    a(law.xmu, "xmu");
    a(law.dampflag, "dampflag");
    a(law.limit_damping, "limit_damping");
    a(law.tangential_override, "tangential override");
    a(law.kt_override, "kt");
    a(law.gamma_t_override, "gamma_t");
    a(law.defined, "pair style set");
}

template <class A> void transfer(A &a, Box &box) {
    for (int k = 0; k < 3; ++k) {
        a(box.lo[k], "box lo");
        a(box.hi[k], "box hi");
        a(box.periodic[k], "periodic flag");
    }
    a(box.defined, "box set");
}

template <class A> void transfer(A &a, Particles &p) {
    a(p.x, "positions");
    a(p.v, "velocities");
    a(p.omega, "angular velocities");
    a(p.force, "forces");
    a(p.torque, "torques");
    a(p.radius, "radii");
    a(p.mass, "masses");
    a(p.id, "ids");
    a(p.image, "images");
    // Format 1 holds types and LAMMPS ids for every particle; a system that has none
    // stores none in memory (0 and -1 for all), and gets none back from such a file.
    constexpr bool saving = std::is_same<A, Writer>::value;
    if (saving) {
        std::vector<int32_t> types(p.size());
        std::vector<int64_t> lammps_ids(p.size());
        for (size_t i = 0; i < p.size(); ++i) {
            types[i] = p.type_of(i);
            lammps_ids[i] = p.lammps_id(i);
        }
        a(types, "types");
        a(lammps_ids, "LAMMPS ids");
    } else {
        a(p.type, "types");
        a(p.external_id, "LAMMPS ids");
        if (p.type.size() != p.size() || p.external_id.size() != p.size())
            fail(GRAN_ERR_FORMAT, "the checkpoint is corrupt: its types or LAMMPS ids do not match "
                                  "the number of particles");
        if (std::all_of(p.type.begin(), p.type.end(), [](int32_t t) { return t == 0; }))
            std::vector<int32_t>().swap(p.type);
        if (std::all_of(p.external_id.begin(), p.external_id.end(), [](int64_t id) { return id == -1; }))
            std::vector<int64_t>().swap(p.external_id);
    }
    a(p.frozen, "frozen flags");
    a(p.external, "external forces");
    a(p.wall_shear, "wall shear history");
    uint64_t walls = p.walls;
    a(walls, "wall count");
    p.walls = static_cast<size_t>(walls);
    a(p.slot, "id map");
}

template <class A> void transfer(A &a, Wall &w) {
    a(w.shape, "wall shape");
    a(w.axis, "wall axis");
    a(w.position, "wall position");
    a(w.side, "wall side");
    a(w.center[0], "wall center");
    a(w.center[1], "wall center");
    a(w.radius, "wall radius");
    a(w.own_law, "wall law flag");
    transfer(a, w.law);
    a(w.wiggle_axis, "wiggle axis");
    a(w.amplitude, "wiggle amplitude");
    a(w.period, "wiggle period");
    a(w.wiggle_start, "wiggle start");
    for (double &o : w.offset) a(o, "wall offset");
    a(w.shear_axis, "shear axis");
    a(w.shear_speed, "shear speed");
    for (double &f : w.force) a(f, "wall force");
}

template <class A> void transfer(A &a, NeighborList &list) {
    a(list.row_start_, "neighbor rows");
    a(list.entry_, "neighbor entries");
    // history in the form of format 1: 3 values and a flag for every entry
    std::vector<double> history;
    std::vector<unsigned char> set;
    constexpr bool saving = std::is_same<A, Writer>::value;
    if (saving) list.export_history(history, set);
    a(history, "shear history");
    a(set, "shear history flags");
    if (!saving) list.import_history(history, set);
    a(list.xhold_, "positions at the last build");
    a(list.carried_, "carried history");
    for (auto &shift : list.shift_)
        for (double &s : shift) a(s, "image shifts");
}

template <class A> void transfer(A &a, Tracker &t) {
    a(t.records_, "contact records");
    Channels &c = t.channels_;
    for (std::vector<double> *v : {&c.f_damp_n, &c.f_damp_t, &c.t_damp_t, &c.f_spring, &c.t_spring,
                                   &c.f_ext, &c.t_ext})
        a(*v, "force parts");
    a(t.sums_, "contact sums");
    a(t.evaluated_, "tracking evaluated");
}

template <class A> void transfer(A &a, EnergyLedger &e) {
    a(e.started_, "budget started");
    for (double *v : {&e.initial_, &e.injected_, &e.potential_start_, &e.mechanical_end_, &e.damp_n_,
                      &e.damp_t_, &e.slide_, &e.numerical_, &e.walls_, &e.external_, &e.elastic_last_})
        a(*v, "energy budget");
    a(e.stepped_, "budget stepped");
}

template <class A> void transfer(A &a, System &s) {
    transfer(a, s.box_);
    transfer(a, s.law_);
    a(s.dt_, "timestep");
    a(s.skin_, "skin");
    for (double &g : s.gravity_) a(g, "gravity");
    a(s.step_, "step");
    a(s.time_, "time");
    uint64_t contacts = s.contacts_, wall_contacts = s.wall_contacts_;
    a(contacts, "contact count");
    a(wall_contacts, "wall contact count");
    s.contacts_ = static_cast<size_t>(contacts);
    s.wall_contacts_ = static_cast<size_t>(wall_contacts);
    // 0: none due; 1: a setup on a fresh list; 2: a setup evaluation alone (held
    // external forces changed)
    uint8_t setup = s.needs_setup_ ? 1 : s.fields_changed_ ? 2 : 0;
    a(setup, "setup flag");
    if (setup > 2) fail(GRAN_ERR_FORMAT, "the checkpoint is corrupt: its setup flag is not 0, 1 or 2");
    if (!std::is_same<A, Writer>::value) {
        s.needs_setup_ = setup == 1;
        s.fields_changed_ = setup == 2;
    }
    transfer(a, s.p_);
    uint64_t walls = s.walls_.size();
    a(walls, "walls");
    if (walls > 1000000) fail(GRAN_ERR_FORMAT, "the checkpoint is corrupt: it claims " + std::to_string(walls) + " walls");
    s.walls_.resize(static_cast<size_t>(walls));
    for (Wall &w : s.walls_) transfer(a, w);
    transfer(a, s.neighbors_);
    a(s.pending_history_, "pending history");
    a(s.tracking_, "tracking flag");
    transfer(a, s.tracker_);
    transfer(a, s.ledger_);
}

std::string save_checkpoint(const System &sys) {
    Writer payload;
    transfer(payload, const_cast<System &>(sys));
    Writer out;
    out.bytes.append(kMagic, sizeof kMagic);
    out(kByteOrder, "");
    out(kFormat, "");
    out(static_cast<uint64_t>(payload.bytes.size()), "");
    out.bytes += payload.bytes;
    out(fnv1a(reinterpret_cast<const unsigned char *>(payload.bytes.data()), payload.bytes.size()), "");
    return out.bytes;
}

std::unique_ptr<System> load_checkpoint(const unsigned char *bytes, size_t size) {
    if (size < sizeof kMagic || std::memcmp(bytes, kMagic, sizeof kMagic) != 0)
        fail(GRAN_ERR_FORMAT, "not a libgran checkpoint (it does not start with GRANSAVE)");
    if (size < kHeader)
        fail(GRAN_ERR_FORMAT, "the checkpoint is truncated: it ends inside its header");
    Reader header(bytes + sizeof kMagic, bytes + kHeader);
    uint32_t order, format;
    uint64_t length;
    header(order, "byte order");
    header(format, "format version");
    header(length, "payload size");
    if (order == 0x04030201)
        fail(GRAN_ERR_FORMAT, "the checkpoint was written on a machine of the other byte order; "
                              "load it where it was written");
    if (order != kByteOrder) fail(GRAN_ERR_FORMAT, "the checkpoint's header is corrupt");
    if (format != kFormat)
        fail(GRAN_ERR_FORMAT, "the checkpoint has format version " + std::to_string(format) +
                                  "; this libgran reads version " + std::to_string(kFormat));
    const size_t present = size >= kHeader + 8 ? size - kHeader - 8 : 0;
    if (size < kHeader + 8 || length != present)
        fail(GRAN_ERR_FORMAT, "the checkpoint is truncated or has bytes appended: its header "
                              "promises " + std::to_string(length) + " bytes of state, and " +
                                  std::to_string(present) + " are there");
    const unsigned char *payload = bytes + kHeader;
    uint64_t checksum;
    std::memcpy(&checksum, payload + length, sizeof checksum);
    if (checksum != fnv1a(payload, static_cast<size_t>(length)))
        fail(GRAN_ERR_FORMAT, "the checkpoint is corrupt: its checksum does not match");
    auto sys = std::make_unique<System>();
    Reader reader(payload, payload + length);
    transfer(reader, *sys);
    if (!reader.done()) fail(GRAN_ERR_FORMAT, "the checkpoint is corrupt: bytes are left over");
    sys->validate_restored();
    return sys;
}

} // namespace gran
