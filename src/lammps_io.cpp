// LAMMPS data files (atom_style sphere) in, LAMMPS text dumps out. The reader parses
// the whole file into plain arrays before it touches the system, so that a file with
// an error anywhere adds nothing.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>


#include "error.hpp"
#include "io.hpp"

namespace gran {

namespace {

// One line of the file: its whitespace-separated fields, and the comment after '#'.
struct Line {
    size_t number = 0; // from 1
    std::vector<std::string_view> fields;
    std::string_view comment;

    // The fields joined by single spaces: how a keyword ("atom types") is compared.
    std::string words(size_t from = 0) const {
        std::string s;
        for (size_t k = from; k < fields.size(); ++k) {
            if (k > from) s += ' ';
            s.append(fields[k].data(), fields[k].size());
        }
        return s;
    }
};

class Lines {
public:
    explicit Lines(std::string_view text) : text_(text) {}

    // The next line with at least one field; false at the end of the file.
    bool next(Line &line) {
        while (pos_ < text_.size()) {
            size_t end = text_.find('\n', pos_);
            if (end == std::string_view::npos) end = text_.size();
            std::string_view body = text_.substr(pos_, end - pos_);
            pos_ = end + 1;
            line.number = ++number_;
            line.fields.clear();
            line.comment = {};
            const size_t hash = body.find('#');
            if (hash != std::string_view::npos) {
                line.comment = body.substr(hash + 1);
                body = body.substr(0, hash);
            }
            split(body, line.fields);
            if (!line.fields.empty()) return true;
        }
        return false;
    }
    size_t last_number() const { return number_; }

    // Pass over the next line, whatever it holds.
    void skip() {
        const size_t end = text_.find('\n', pos_);
        pos_ = end == std::string_view::npos ? text_.size() : end + 1;
        ++number_;
    }

    static void split(std::string_view s, std::vector<std::string_view> &out) {
        static constexpr std::string_view kSpace = " \t\r\v\f";
        size_t k = s.find_first_not_of(kSpace);
        while (k != std::string_view::npos) {
            const size_t end = std::min(s.find_first_of(kSpace, k), s.size());
            out.push_back(s.substr(k, end - k));
            k = s.find_first_not_of(kSpace, end);
        }
    }

private:
    std::string_view text_;
    size_t pos_ = 0, number_ = 0;
};

// from_chars, which ignores the C locale, with the leading '+' that printf may write.
template <class T> bool parse_number(std::string_view s, T &out, std::errc &ec) {
    const char *b = s.data(), *e = s.data() + s.size();
    if (b != e && *b == '+') ++b;
    if (b == e || (b != s.data() && *b == '-')) {
        ec = std::errc::invalid_argument;
        return false;
    }
    const std::from_chars_result r = std::from_chars(b, e, out);
    ec = r.ec;
    return r.ec == std::errc() && r.ptr == e;
}

// The parsed file: everything it says, in file order, before any check against the
// system.
struct DataFile {
    int64_t natoms = 0;
    int64_t ntypes = -1; // not given
    double lo[3] = {-0.5, -0.5, -0.5}, hi[3] = {0.5, 0.5, 0.5}; // LAMMPS's defaults
    size_t box_line[3] = {0, 0, 0};                              // 0: default bounds
    // Atoms, in file order
    std::vector<int64_t> id;
    std::vector<int32_t> type, image;
    std::vector<double> diameter, density, x, v, omega;
    std::vector<size_t> line;
    std::unordered_map<int64_t, size_t> index; // LAMMPS id -> row
};

class DataReader {
public:
    DataReader(const std::string &path, const System &sys) : path_(path), sys_(sys) {}

    void parse(std::string_view text, DataFile &out) {
        d_ = &out;
        text_size_ = text.size();
        Lines lines(text);
        lines.skip(); // the title, as LAMMPS always skips the first line
        Line line;
        bool have_line = lines.next(line);
        // header: lines that begin with a number
        while (have_line && starts_numeric(line)) {
            header_line(line);
            have_line = lines.next(line);
        }
        sys_.require_room(static_cast<size_t>(d_->natoms)); // before reserving room for them
        bool atoms = false, velocities = false, masses = false;
        while (have_line) {
            const std::string keyword = line.words();
            if (keyword == "Atoms") {
                once(atoms, line, keyword);
                atom_style_hint(line);
                read_atoms(lines, line);
            } else if (keyword == "Velocities") {
                once(velocities, line, keyword);
                if (!atoms) bad(line.number, "the Velocities section must come after the Atoms section");
                read_velocities(lines, line);
            } else if (keyword == "Masses") {
                once(masses, line, keyword);
                if (d_->ntypes < 0)
                    bad(line.number, "a Masses section needs 'N atom types' in the header");
                for (int64_t k = 0; k < d_->ntypes; ++k) section_line(lines, line, "Masses", k, d_->ntypes);
            } else if (starts_numeric(line)) {
                bad(line.number, "expected a section keyword (Atoms, Velocities), found '" +
                                     std::string(line.fields[0]) +
                                     "...'; does the last section have more lines than the header announces?");
            } else {
                bad(line.number, "section '" + keyword +
                                     "' is not read by libgran: atom_style sphere data has Atoms, "
                                     "Velocities and Masses");
            }
            have_line = lines.next(line);
        }
        if (!atoms && d_->natoms > 0)
            bad(lines.last_number(), "the file ends without an Atoms section; the header announces " +
                                   std::to_string(d_->natoms) + " atoms");
    }

    [[noreturn]] void bad(size_t line, const std::string &what) const {
        fail(GRAN_ERR_FORMAT, "'" + path_ + "', line " + std::to_string(line) + ": " + what);
    }

private:
    static bool starts_numeric(const Line &line) {
        const char c = line.fields[0][0];
        return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.';
    }

    void once(bool &seen, const Line &line, const std::string &keyword) const {
        if (seen) bad(line.number, "a second " + keyword + " section");
        seen = true;
    }

    double real(const Line &line, size_t k, const char *name) const {
        double value;
        std::errc ec;
        if (!parse_number(line.fields[k], value, ec))
            bad(line.number, std::string(name) + " = '" + std::string(line.fields[k]) + "' " +
                                 (ec == std::errc::result_out_of_range ? "is beyond the range of doubles"
                                                                       : "is not a number"));
        if (!std::isfinite(value))
            bad(line.number, std::string(name) + " = '" + std::string(line.fields[k]) + "' is not finite");
        return value;
    }

    int64_t integer(const Line &line, size_t k, const char *name, int64_t min, int64_t max) const {
        int64_t value;
        std::errc ec;
        if (!parse_number(line.fields[k], value, ec) && ec != std::errc::result_out_of_range)
            bad(line.number, std::string(name) + " = '" + std::string(line.fields[k]) + "' is not an integer");
        if (ec == std::errc::result_out_of_range || value < min || value > max)
            bad(line.number, std::string(name) + " = " + std::string(line.fields[k]) +
                                 (max == INT64_MAX ? " must be >= " + std::to_string(min)
                                                   : " must lie in [" + std::to_string(min) + ", " +
                                                         std::to_string(max) + "]"));
        return value;
    }

    void header_line(const Line &line) {
        static const char *const kAxis[3][2] = {{"xlo", "xhi"}, {"ylo", "yhi"}, {"zlo", "zhi"}};
        const size_t n = line.fields.size();
        for (int a = 0; a < 3; ++a)
            if (n == 4 && line.fields[2] == kAxis[a][0] && line.fields[3] == kAxis[a][1]) {
                d_->lo[a] = real(line, 0, kAxis[a][0]);
                d_->hi[a] = real(line, 1, kAxis[a][1]);
                if (!(d_->hi[a] > d_->lo[a]))
                    bad(line.number, std::string(kAxis[a][1]) + " must be greater than " + kAxis[a][0]);
                d_->box_line[a] = line.number;
                return;
            }
        if (n == 6 && line.words(3) == "xy xz yz")
            bad(line.number, "tilted (triclinic) boxes are not supported");
        const std::string keyword = line.words(1);
        if (keyword == "atoms") {
            d_->natoms = integer(line, 0, "atoms", 0, INT64_MAX);
        } else if (keyword == "atom types") {
            d_->ntypes = integer(line, 0, "atom types", 1, INT32_MAX);
        } else if (keyword == "bonds" || keyword == "angles" || keyword == "dihedrals" ||
                   keyword == "impropers" || keyword == "ellipsoids" || keyword == "lines" ||
                   keyword == "triangles" || keyword == "bodies") {
            if (const int64_t count = integer(line, 0, keyword.c_str(), 0, INT64_MAX))
                bad(line.number, "the header gives " + std::to_string(count) + " " + keyword +
                                     "; atom_style sphere has none");
        } else if (keyword == "bond types" || keyword == "angle types" || keyword == "dihedral types" ||
                   keyword == "improper types" || keyword.rfind("extra ", 0) == 0) {
            integer(line, 0, keyword.c_str(), 0, INT64_MAX); // counts that matter only with bonds
        } else {
            bad(line.number, "unknown header line '" + line.words() + "'");
        }
    }

    void atom_style_hint(const Line &line) const {
        std::vector<std::string_view> hint;
        Lines::split(line.comment, hint);
        if (!hint.empty() && hint[0] != "sphere" && hint[0] != "granular")
            bad(line.number, "the Atoms section is of atom style '" + std::string(hint[0]) +
                                 "'; libgran reads sphere (or granular)");
    }

    // The k-th of count lines of a section, which must be there.
    void section_line(Lines &lines, Line &line, const char *section, int64_t k, int64_t count) const {
        if (!lines.next(line))
            bad(lines.last_number(), std::string("the file ends after ") + std::to_string(k) + " of the " +
                                         std::to_string(count) + " " + section + " lines the header announces");
        if (!starts_numeric(line))
            bad(line.number, std::string("the ") + section + " section ends after " + std::to_string(k) +
                                 " of the " + std::to_string(count) +
                                 " lines the header announces, at '" + line.words() + "'");
    }

    void read_atoms(Lines &lines, Line &line) {
        const size_t n = static_cast<size_t>(d_->natoms);
        // room for the atoms the file can hold: a header may promise more than there are
        // lines, but an Atoms line takes at least 14 characters
        const size_t room = std::min(n, text_size_ / 14 + 1);
        d_->id.reserve(room);
        d_->type.reserve(room);
        d_->diameter.reserve(room);
        d_->density.reserve(room);
        d_->line.reserve(room);
        d_->x.reserve(3 * room);
        d_->image.reserve(3 * room);
        d_->index.reserve(room);
        const int64_t max_type = d_->ntypes < 0 ? INT32_MAX : d_->ntypes;
        static const char *const kX[3] = {"x", "y", "z"}, *const kImage[3] = {"ix", "iy", "iz"};
        for (size_t k = 0; k < n; ++k) {
            section_line(lines, line, "Atoms", static_cast<int64_t>(k), d_->natoms);
            const size_t nf = line.fields.size();
            if (nf != 7 && nf != 10)
                bad(line.number, "an Atoms line of atom style sphere has 7 or 10 fields, "
                                 "id type diameter density x y z [ix iy iz]; this one has " +
                                     std::to_string(nf));
            const int64_t id = integer(line, 0, "id", 1, INT64_MAX);
            const auto [seen, fresh] = d_->index.emplace(id, k);
            if (!fresh)
                bad(line.number, "id " + std::to_string(id) + " is given twice (also at line " +
                                     std::to_string(d_->line[seen->second]) + ")");
            d_->id.push_back(id);
            d_->line.push_back(line.number);
            d_->type.push_back(static_cast<int32_t>(integer(line, 1, "type", 1, max_type)));
            const double diameter = real(line, 2, "diameter");
            if (!(diameter > 0.0))
                bad(line.number, "diameter = " + num(diameter) +
                                     " must be > 0 (libgran has no point particles)");
            const double density = real(line, 3, "density");
            if (!(density > 0.0)) bad(line.number, "density = " + num(density) + " must be > 0");
            double mass;
            if (!sphere_mass(0.5 * diameter, density, mass))
                bad(line.number, "diameter " + num(diameter) + " with density " + num(density) +
                                     " gives a mass or moment of inertia beyond the range of doubles");
            d_->diameter.push_back(diameter);
            d_->density.push_back(density);
            for (int a = 0; a < 3; ++a) d_->x.push_back(real(line, 4 + static_cast<size_t>(a), kX[a]));
            for (int a = 0; a < 3; ++a)
                d_->image.push_back(nf == 10 ? static_cast<int32_t>(integer(
                                                   line, 7 + static_cast<size_t>(a), kImage[a], INT32_MIN, INT32_MAX))
                                             : 0);
        }
    }

    void read_velocities(Lines &lines, Line &line) {
        const size_t n = d_->id.size();
        d_->v.assign(3 * n, 0.0);
        d_->omega.assign(3 * n, 0.0);
        std::vector<size_t> given(n, 0); // the line that gave each row's velocity
        static const char *const kName[6] = {"vx", "vy", "vz", "wx", "wy", "wz"};
        for (size_t k = 0; k < n; ++k) {
            section_line(lines, line, "Velocities", static_cast<int64_t>(k), d_->natoms);
            if (line.fields.size() != 7)
                bad(line.number, "a Velocities line of atom style sphere has 7 fields, "
                                 "id vx vy vz wx wy wz; this one has " +
                                     std::to_string(line.fields.size()));
            const int64_t id = integer(line, 0, "id", 1, INT64_MAX);
            const auto row = d_->index.find(id);
            if (row == d_->index.end())
                bad(line.number, "Velocities id " + std::to_string(id) + " is not in the Atoms section");
            const size_t i = row->second;
            if (given[i])
                bad(line.number, "Velocities id " + std::to_string(id) + " is given twice (also at line " +
                                     std::to_string(given[i]) + ")");
            given[i] = line.number;
            for (size_t c = 0; c < 6; ++c) (c < 3 ? d_->v : d_->omega)[3 * i + c % 3] = real(line, 1 + c, kName[c]);
        }
    }

    const std::string &path_;
    const System &sys_;
    DataFile *d_ = nullptr;
    size_t text_size_ = 0;
};

} // namespace

size_t read_lammps_data(System &sys, const std::string &path) {
    const std::string text = read_file(path);
    DataFile d;
    DataReader reader(path, sys);
    reader.parse(text, d);

    // the box: the system's, which the header must match, or the header's, non-periodic
    const Box &box = sys.box();
    static const char *const kAxis[3] = {"x", "y", "z"};
    if (box.defined)
        for (int a = 0; a < 3; ++a)
            if (d.lo[a] != box.lo[a] || d.hi[a] != box.hi[a])
                fail(GRAN_ERR_STATE, "'" + path + "', " +
                                         (d.box_line[a] ? "line " + std::to_string(d.box_line[a]) + ": the "
                                                        : std::string("no bounds in the header: the default ")) +
                                         kAxis[a] + " bounds [" + num(d.lo[a]) + ", " + num(d.hi[a]) +
                                         "] differ from the box's [" + num(box.lo[a]) + ", " +
                                         num(box.hi[a]) + "]; give the file's box to gran_set_box, or none");
    bool periodic[3];
    for (int a = 0; a < 3; ++a) periodic[a] = box.defined && box.periodic[a];

    const size_t n = d.id.size();
    for (size_t k = 0; k < n; ++k)
        for (int a = 0; a < 3; ++a) {
            if (periodic[a]) continue;
            const size_t c = 3 * k + static_cast<size_t>(a);
            if (d.image[c] != 0)
                reader.bad(d.line[k], std::string("image flag i") + kAxis[a] + " = " + std::to_string(d.image[c]) +
                                          " on the non-periodic " + kAxis[a] +
                                          " axis; call gran_set_box with that axis periodic before reading");
            if (d.x[c] < d.lo[a] || d.x[c] > d.hi[a])
                reader.bad(d.line[k], std::string(kAxis[a]) + " = " + num(d.x[c]) + " lies outside [" +
                                          num(d.lo[a]) + ", " + num(d.hi[a]) + "] on the non-periodic " +
                                          kAxis[a] + " axis");
        }
    const Particles &p = sys.particles();
    for (size_t i = 0; i < p.size(); ++i) {
        const auto row = d.index.find(p.lammps_id(i));
        if (p.lammps_id(i) >= 0 && row != d.index.end())
            fail(GRAN_ERR_STATE, "'" + path + "', line " + std::to_string(d.line[row->second]) +
                                     ": LAMMPS id " + std::to_string(p.lammps_id(i)) +
                                     " is already held by particle " + std::to_string(p.id[i]) +
                                     " of the system");
    }

    // in ascending LAMMPS id order, so that libgran ids follow them
    std::vector<size_t> order(n);
    for (size_t k = 0; k < n; ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return d.id[a] < d.id[b]; });
    std::vector<double> x(3 * n), v(3 * n, 0.0), omega(3 * n, 0.0), radius(n), density(n);
    std::vector<int32_t> type(n), image(3 * n);
    std::vector<int64_t> external_id(n);
    for (size_t k = 0; k < n; ++k) {
        const size_t i = order[k];
        for (size_t c = 0; c < 3; ++c) {
            x[3 * k + c] = d.x[3 * i + c];
            image[3 * k + c] = d.image[3 * i + c];
            if (!d.v.empty()) {
                v[3 * k + c] = d.v[3 * i + c];
                omega[3 * k + c] = d.omega[3 * i + c];
            }
        }
        radius[k] = 0.5 * d.diameter[i]; // as LAMMPS's atom_style sphere
        density[k] = d.density[i];
        type[k] = d.type[i];
        external_id[k] = d.id[i];
    }
    Imported imported;
    imported.type = type.data();
    imported.external_id = external_id.data();
    imported.image = image.data();

    const bool had_box = box.defined;
    if (!had_box) sys.set_box(d.lo, d.hi, periodic);
    try {
        if (n) sys.add_particles(n, x.data(), v.data(), omega.data(), radius.data(), density.data(), nullptr,
                                 imported);
    } catch (...) {
        if (!had_box) sys.clear_box();
        throw;
    }
    return n;
}

void write_lammps_dump(const System &sys, const std::string &path, bool append) {
    const Box &box = sys.box();
    if (!box.defined)
        fail(GRAN_ERR_STATE, "the box is not set; a dump needs one (gran_set_box or gran_read_lammps_data)");
    AtomicFile out(path);
    if (append) out.copy_target();
    const Particles &p = sys.particles();
    out.print("ITEM: TIMESTEP\n%lld\nITEM: NUMBER OF ATOMS\n%zu\nITEM: BOX BOUNDS", static_cast<long long>(sys.current_step()),
              p.size());
    for (int a = 0; a < 3; ++a) out.print("%s", box.periodic[a] ? " pp" : " ff");
    out.print("\n");
    for (int a = 0; a < 3; ++a) out.print("%.17g %.17g\n", box.lo[a], box.hi[a]);
    out.print("ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz fx fy fz\n");
    p.in_id_order([&](size_t, size_t i) {
        double x[3];
        int32_t image[3];
        sys.wrapped(i, x, image);
        const double *v = &p.v[3 * i], *w = &p.omega[3 * i], *f = &p.force[3 * i];
        const int64_t id = p.lammps_id(i) >= 0 ? p.lammps_id(i) : p.id[i] + 1;
        out.print("%lld %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                  static_cast<long long>(id), static_cast<int>(p.type_of(i)), p.radius[i], x[0], x[1], x[2], v[0],
                  v[1], v[2], w[0], w[1], w[2], f[0], f[1], f[2]);
    });
    out.commit();
}

} // namespace gran
