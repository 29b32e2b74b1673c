// The docs/PAPER.md §6 reward system built in fuzzylite 6.0's C++ API, evaluated over a
// grid.
//
// Usage: fuzzylite_reward GRID.csv OUT.csv REPEATS
//   GRID.csv  header `d,e`, one input pair per line
//   OUT.csv   written: `d,e,reward` (reward empty where fuzzylite returns NaN, i.e. no rule
//             fired), the input fields copied verbatim so every engine sees the same strings
//   REPEATS   how many timed passes over the whole grid
// Prints one line to stdout: `fuzzylite ns_per_eval_median=<x> evals_per_pass=<n> passes=<r>`,
// the median over passes of (pass wall time / points in the grid).
//
// Operators as docs/PAPER.md §6: AND = Minimum, OR = Maximum, implication = Minimum,
// aggregation = Maximum, defuzzifier = Centroid at fuzzylite's default resolution (100).

#include <fl/Headers.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace {

fl::InputVariable* make_input(const std::string& name) {
    auto* v = new fl::InputVariable;
    v->setName(name);
    v->setEnabled(true);
    v->setRange(-10.0, 10.0);
    // docs/PAPER.md §6 clamps inputs to the universe; the grid stays inside it anyway.
    v->setLockValueInRange(true);
    v->addTerm(new fl::Trapezoid("VB", -10.0, -10.0, -6.0, -3.0));
    v->addTerm(new fl::Triangle("BD", -6.0, -3.0, 0.0));
    v->addTerm(new fl::Triangle("NM", -3.0, 0.0, 3.0));
    v->addTerm(new fl::Triangle("GD", 0.0, 3.0, 6.0));
    v->addTerm(new fl::Trapezoid("VG", 3.0, 6.0, 10.0, 10.0));
    return v;
}

fl::Engine* make_engine() {
    auto* engine = new fl::Engine;
    engine->setName("reward");
    engine->addInputVariable(make_input("d"));
    engine->addInputVariable(make_input("e"));

    auto* out = new fl::OutputVariable;
    out->setName("reward");
    out->setEnabled(true);
    out->setRange(-1.0, 1.0);
    out->setLockValueInRange(false);
    out->setAggregation(new fl::Maximum);
    out->setDefuzzifier(new fl::Centroid(fl::IntegralDefuzzifier::defaultResolution()));
    out->setDefaultValue(fl::nan);
    out->setLockPreviousValue(false);
    out->addTerm(new fl::Triangle("E", -1.0, -1.0, -0.5));
    out->addTerm(new fl::Triangle("D", -1.0, -0.5, 0.0));
    out->addTerm(new fl::Triangle("C", -0.5, 0.0, 0.5));
    out->addTerm(new fl::Triangle("B", 0.0, 0.5, 1.0));
    out->addTerm(new fl::Triangle("A", 0.5, 1.0, 1.0));
    engine->addOutputVariable(out);

    auto* rules = new fl::RuleBlock;
    rules->setName("table3");
    rules->setEnabled(true);
    rules->setConjunction(new fl::Minimum);
    rules->setDisjunction(new fl::Maximum);
    rules->setImplication(new fl::Minimum);
    rules->setActivation(new fl::General);
    // docs/PAPER.md §6 Table 3: rows d, columns e.
    const char* cols[5] = {"VG", "GD", "NM", "BD", "VB"};
    const char* rows[5] = {"VG", "GD", "NM", "BD", "VB"};
    const char* table[5][5] = {
        {"A", "B", "C", "D", "E"},
        {"B", "C", "C", "D", "E"},
        {"C", "C", "C", "C", "C"},
        {"E", "D", "C", "C", "C"},
        {"E", "D", "C", "C", "C"},
    };
    for (int r = 0; r < 5; ++r) {
        for (int c = 0; c < 5; ++c) {
            std::string text = std::string("if d is ") + rows[r] + " and e is " + cols[c] +
                               " then reward is " + table[r][c];
            rules->addRule(fl::Rule::parse(text, engine));
        }
    }
    engine->addRuleBlock(rules);
    return engine;
}

struct Point {
    std::string d_text, e_text;
    double d, e;
};

std::vector<Point> read_grid(const char* path) {
    std::ifstream in(path);
    if (!in) {
        std::cerr << "fuzzylite_reward: cannot open grid " << path << "\n";
        std::exit(2);
    }
    std::string line;
    std::getline(in, line);
    if (line != "d,e") {
        std::cerr << "fuzzylite_reward: " << path << ": header must be `d,e`, found `" << line
                  << "`\n";
        std::exit(2);
    }
    std::vector<Point> pts;
    std::size_t lineno = 1;
    while (std::getline(in, line)) {
        ++lineno;
        if (line.empty()) continue;
        auto comma = line.find(',');
        if (comma == std::string::npos) {
            std::cerr << "fuzzylite_reward: " << path << ":" << lineno << ": expected `d,e`\n";
            std::exit(2);
        }
        Point p;
        p.d_text = line.substr(0, comma);
        p.e_text = line.substr(comma + 1);
        char* end = nullptr;
        p.d = std::strtod(p.d_text.c_str(), &end);
        p.e = std::strtod(p.e_text.c_str(), &end);
        pts.push_back(p);
    }
    return pts;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 4) {
        std::cerr << "usage: fuzzylite_reward GRID.csv OUT.csv REPEATS\n";
        return 2;
    }
    const std::vector<Point> grid = read_grid(argv[1]);
    const int repeats = std::max(1, std::atoi(argv[3]));

    fl::Engine* engine = make_engine();
    std::string status;
    if (!engine->isReady(&status)) {
        std::cerr << "fuzzylite_reward: engine not ready:\n" << status << "\n";
        return 1;
    }
    fl::InputVariable* d = engine->getInputVariable("d");
    fl::InputVariable* e = engine->getInputVariable("e");
    fl::OutputVariable* out = engine->getOutputVariable("reward");

    // One untimed pass that records the outputs.
    {
        std::ofstream csv(argv[2]);
        csv << "d,e,reward\n";
        char buf[64];
        for (const Point& p : grid) {
            d->setValue(p.d);
            e->setValue(p.e);
            engine->process();
            const double y = out->getValue();
            csv << p.d_text << ',' << p.e_text << ',';
            if (!std::isnan(y)) {
                std::snprintf(buf, sizeof buf, "%.17g", y);
                csv << buf;
            }
            csv << '\n';
        }
    }

    // Timed passes: the whole grid, so inputs vary the way they do in use.
    std::vector<double> per_eval_ns;
    volatile double sink = 0.0;
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        for (const Point& p : grid) {
            d->setValue(p.d);
            e->setValue(p.e);
            engine->process();
            sink = sink + out->getValue();
        }
        const auto t1 = std::chrono::steady_clock::now();
        const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count();
        per_eval_ns.push_back(ns / static_cast<double>(grid.size()));
    }
    std::sort(per_eval_ns.begin(), per_eval_ns.end());
    const double median = per_eval_ns[per_eval_ns.size() / 2];
    std::printf("fuzzylite ns_per_eval_median=%.1f evals_per_pass=%zu passes=%d resolution=%d\n",
                median, grid.size(), repeats, fl::IntegralDefuzzifier::defaultResolution());
    delete engine;
    return 0;
}
