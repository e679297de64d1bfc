// BehaviorTree.CPP conformance harness for person-search trees (run by
// crates/cli/tests/btcpp_cpp.rs).
//
// It registers WaitForPerson, SearchPath and ReturnTo as port-declaring stateful actions with
// exactly the ports person-search's exporter writes (the README's "ROS 2 / Nav2" table), as a
// robot's own nodes would, and with Nav2's string conversions for the PoseStamped and Path
// ports (stand-in message structs: no ROS install needed). Then
//
//   btcpp_harness manifest
//       prints every registered port: "port <ID> <input|output> <name> <type>";
//   btcpp_harness run <direct|autoremap|model> <frame_id> <tree.xml> <scripts.txt> <max_ticks>
//       loads the exported file, either as the main tree (direct) or as a
//       <SubTree ID="PersonSearch"/> of a small navigator tree (autoremap: with
//       _autoremap="true", the file registered with registerBehaviorTreeFromFile; model: no
//       remapping, the SubTree model's defaults apply, the file pulled in by an
//       <include path="..."/> of a navigator file written next to it), ticks it
//       until it stops returning RUNNING, the leaves replaying the scripted statuses by
//       instance name (FAILURE once a script is used up), and prints
//         "trace +NAME" (leaf started), "trace NAME" (ticked while running), "trace !NAME"
//         (halted); "input NAME PORT VALUE" for every input port as the node read it
//         (re-serialised from the parsed value); "found NAME" when a leaf writes the person;
//         "return ID POSE" when ReturnTo starts; "caller ID POSE" (navigator modes) when the
//         caller reads the SubTree's outputs; finally "status S" and "ticks N".
//
// Every input port is read with its declared type: a missing or unparsable value, a frame id
// other than <frame_id>, an unregistered node or an undeclared port is an error (exit 1 with a
// message on stderr).

#include <behaviortree_cpp/bt_factory.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

// Stand-ins for the ROS messages the ports carry (the fields Nav2's conversions fill).
namespace std_msgs::msg {
struct Header {
  int64_t stamp = 0;  // rclcpp::Time nanoseconds
  std::string frame_id;
};
}  // namespace std_msgs::msg

namespace geometry_msgs::msg {
struct PoseStamped {
  std_msgs::msg::Header header;
  double position[3] = {0, 0, 0};
  double orientation[4] = {0, 0, 0, 1};  // x, y, z, w
};
}  // namespace geometry_msgs::msg

namespace nav_msgs::msg {
struct Path {
  std_msgs::msg::Header header;
  std::vector<geometry_msgs::msg::PoseStamped> poses;
};
}  // namespace nav_msgs::msg

using geometry_msgs::msg::PoseStamped;
using nav_msgs::msg::Path;

namespace {

PoseStamped poseFromParts(const std::vector<BT::StringView>& parts, size_t at) {
  PoseStamped p;
  p.header.stamp = BT::convertFromString<int64_t>(parts[at]);
  p.header.frame_id = BT::convertFromString<std::string>(parts[at + 1]);
  for (int k = 0; k < 3; ++k) {
    p.position[k] = BT::convertFromString<double>(parts[at + 2 + k]);
  }
  for (int k = 0; k < 4; ++k) {
    p.orientation[k] = BT::convertFromString<double>(parts[at + 5 + k]);
  }
  return p;
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string poseText(const PoseStamped& p) {
  std::string s = std::to_string(p.header.stamp) + ";" + p.header.frame_id;
  for (double v : p.position) s += ";" + num(v);
  for (double v : p.orientation) s += ";" + num(v);
  return s;
}

std::string pathText(const Path& p) {
  std::string s = std::to_string(p.header.stamp) + ";" + p.header.frame_id;
  for (const auto& q : p.poses) s += ";" + poseText(q);
  return s;
}

}  // namespace

// Nav2's string forms (nav2_behavior_tree bt_conversions.hpp): a PoseStamped is nine
// ';'-separated fields "stamp;frame_id;x;y;z;qx;qy;qz;qw", a Path is "stamp;frame_id" followed
// by nine fields per pose.
namespace BT {
template <>
PoseStamped convertFromString<PoseStamped>(StringView text) {
  auto parts = splitString(text, ';');
  if (parts.size() != 9) {
    throw RuntimeError("invalid number of fields for PoseStamped: ", std::string(text));
  }
  return poseFromParts(parts, 0);
}

template <>
Path convertFromString<Path>(StringView text) {
  auto parts = splitString(text, ';');
  if (parts.size() < 2 || (parts.size() - 2) % 9 != 0) {
    throw RuntimeError("invalid number of fields for Path: ", std::string(text));
  }
  Path path;
  path.header.stamp = convertFromString<int64_t>(parts[0]);
  path.header.frame_id = convertFromString<std::string>(parts[1]);
  for (size_t i = 2; i < parts.size(); i += 9) {
    path.poses.push_back(poseFromParts(parts, i));
  }
  return path;
}
}  // namespace BT

namespace {

std::map<std::string, std::vector<BT::NodeStatus>> g_scripts;
std::map<std::string, size_t> g_used;
std::string g_frame = "map";

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "error: " << msg << std::endl;
  std::exit(1);
}

BT::NodeStatus parseStatus(const std::string& s) {
  if (s == "SUCCESS") return BT::NodeStatus::SUCCESS;
  if (s == "FAILURE") return BT::NodeStatus::FAILURE;
  if (s == "RUNNING") return BT::NodeStatus::RUNNING;
  fail("unknown status " + s);
}

// A custom leaf replaying its script; subclasses read their inputs on start and write the
// found person on SUCCESS.
class Scripted : public BT::StatefulActionNode {
 public:
  Scripted(const std::string& name, const BT::NodeConfig& config)
      : BT::StatefulActionNode(name, config) {}

  BT::NodeStatus onStart() override {
    std::cout << "trace +" << name() << "\n";
    readInputs();
    return next();
  }
  BT::NodeStatus onRunning() override {
    std::cout << "trace " << name() << "\n";
    return next();
  }
  void onHalted() override { std::cout << "trace !" << name() << "\n"; }

 protected:
  virtual void readInputs() = 0;
  virtual void onSuccess() {}

  template <typename T>
  T in(const char* port) {
    auto v = getInput<T>(port);
    if (!v) fail(name() + ": input port " + port + ": " + v.error());
    return v.value();
  }
  void checkFrame(const char* port, const std::string& frame) {
    if (frame != g_frame) fail(name() + ": " + port + " has frame_id " + frame);
  }
  std::string readString(const char* port) {
    auto v = in<std::string>(port);
    std::cout << "input " << name() << " " << port << " " << v << "\n";
    return v;
  }
  double readDouble(const char* port) {
    auto v = in<double>(port);
    std::cout << "input " << name() << " " << port << " " << num(v) << "\n";
    return v;
  }
  PoseStamped readPose(const char* port) {
    auto v = in<PoseStamped>(port);
    checkFrame(port, v.header.frame_id);
    std::cout << "input " << name() << " " << port << " " << poseText(v) << "\n";
    return v;
  }
  Path readPath(const char* port) {
    auto v = in<Path>(port);
    checkFrame(port, v.header.frame_id);
    if (v.poses.empty()) fail(name() + ": " + port + " has no poses");
    for (const auto& p : v.poses) checkFrame(port, p.header.frame_id);
    std::cout << "input " << name() << " " << port << " " << pathText(v) << "\n";
    return v;
  }
  void writePerson(const PoseStamped& where) {
    auto a = setOutput("person_id", "person@" + name());
    auto b = setOutput("person_pose", where);
    if (!a || !b) fail(name() + ": cannot write the found person");
    std::cout << "found " << name() << "\n";
  }

 private:
  BT::NodeStatus next() {
    const auto& s = g_scripts[name()];
    size_t i = g_used[name()]++;
    auto status = i < s.size() ? s[i] : BT::NodeStatus::FAILURE;
    if (status == BT::NodeStatus::SUCCESS) onSuccess();
    return status;
  }
};

BT::PortsList personOutputs() {
  return {BT::OutputPort<std::string>("person_id", "{person_id}", "Id of the person found"),
          BT::OutputPort<PoseStamped>("person_pose", "{person_pose}",
                                      "Pose of the person found")};
}

class WaitForPerson : public Scripted {
 public:
  using Scripted::Scripted;
  static BT::PortsList providedPorts() {
    BT::PortsList ports = {BT::InputPort<std::string>("place", "Name of the place"),
                           BT::InputPort<std::string>("pose", "x;y;yaw"),
                           BT::InputPort<double>("timeout", "seconds"),
                           BT::InputPort<PoseStamped>("wait_pose", "Nav2 PoseStamped")};
    ports.merge(personOutputs());
    return ports;
  }

 private:
  PoseStamped at_;
  void readInputs() override {
    readString("place");
    readString("pose");
    if (readDouble("timeout") < 0) fail(name() + ": negative timeout");
    at_ = readPose("wait_pose");
  }
  void onSuccess() override { writePerson(at_); }
};

class SearchPath : public Scripted {
 public:
  using Scripted::Scripted;
  static BT::PortsList providedPorts() {
    BT::PortsList ports = {BT::InputPort<std::string>("from", "Start place"),
                           BT::InputPort<std::string>("to", "Goal place"),
                           BT::InputPort<std::string>("goal", "x;y;yaw"),
                           BT::InputPort<PoseStamped>("goal_pose", "Nav2 PoseStamped"),
                           BT::InputPort<Path>("path", "Nav2 Path")};
    ports.merge(personOutputs());
    return ports;
  }

 private:
  PoseStamped last_;
  void readInputs() override {
    readString("from");
    readString("to");
    readString("goal");
    readPose("goal_pose");
    last_ = readPath("path").poses.back();
  }
  void onSuccess() override { writePerson(last_); }
};

class ReturnTo : public Scripted {
 public:
  using Scripted::Scripted;
  static BT::PortsList providedPorts() {
    return {BT::InputPort<std::string>("goal", "x;y;yaw"),
            BT::InputPort<PoseStamped>("goal_pose", "Nav2 PoseStamped"),
            BT::InputPort<std::string>("person_id", "{person_id}", "Person to bring back"),
            BT::InputPort<PoseStamped>("person_pose", "{person_pose}", "Where they were found")};
  }

 private:
  void readInputs() override {
    readString("goal");
    readPose("goal_pose");
    auto id = in<std::string>("person_id");
    auto pose = in<PoseStamped>("person_pose");
    std::cout << "return " << id << " " << poseText(pose) << "\n";
  }
};

// The caller of the SubTree in the navigator modes: reads the SubTree's outputs.
class ReportPerson : public BT::SyncActionNode {
 public:
  ReportPerson(const std::string& name, const BT::NodeConfig& config)
      : BT::SyncActionNode(name, config) {}
  static BT::PortsList providedPorts() {
    return {BT::InputPort<std::string>("person_id"), BT::InputPort<PoseStamped>("person_pose")};
  }
  BT::NodeStatus tick() override {
    auto id = getInput<std::string>("person_id");
    auto pose = getInput<PoseStamped>("person_pose");
    if (!id || !pose) fail("the caller cannot read the SubTree's outputs");
    std::cout << "caller " << id.value() << " " << poseText(pose.value()) << "\n";
    return BT::NodeStatus::SUCCESS;
  }
};

const char* kAutoremap = R"(<root BTCPP_format="4" main_tree_to_execute="Navigator">
  <BehaviorTree ID="Navigator">
    <Sequence>
      <SubTree ID="PersonSearch" _autoremap="true"/>
      <ReportPerson person_id="{person_id}" person_pose="{person_pose}"/>
    </Sequence>
  </BehaviorTree>
</root>)";

// Written next to the tree, which it includes by its relative file name.
std::string modelNavigator(const std::string& tree_file) {
  return R"(<root BTCPP_format="4" main_tree_to_execute="Navigator">
  <include path=")" + tree_file + R"("/>
  <BehaviorTree ID="Navigator">
    <Sequence>
      <SubTree ID="PersonSearch"/>
      <ReportPerson person_id="{person_id}" person_pose="{person_pose}"/>
    </Sequence>
  </BehaviorTree>
</root>
)";
}

void registerNodes(BT::BehaviorTreeFactory& f) {
  f.registerNodeType<WaitForPerson>("WaitForPerson");
  f.registerNodeType<SearchPath>("SearchPath");
  f.registerNodeType<ReturnTo>("ReturnTo");
}

const char* direction(BT::PortDirection d) {
  switch (d) {
    case BT::PortDirection::INPUT:
      return "input";
    case BT::PortDirection::OUTPUT:
      return "output";
    default:
      return "inout";
  }
}

void readScripts(const std::string& path) {
  std::ifstream f(path);
  if (!f) fail("cannot read " + path);
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream words(line);
    std::string name, s;
    if (!(words >> name)) continue;
    auto& v = g_scripts[name];
    while (words >> s) v.push_back(parseStatus(s));
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(true);
  try {
    BT::BehaviorTreeFactory factory;
    registerNodes(factory);
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.size() == 1 && args[0] == "manifest") {
      for (const char* id : {"WaitForPerson", "SearchPath", "ReturnTo"}) {
        const auto& m = factory.manifests().at(id);
        for (const auto& [port, info] : m.ports) {
          std::cout << "port " << id << " " << direction(info.direction()) << " " << port << " "
                    << info.typeName() << "\n";
        }
      }
      return 0;
    }
    if (args.size() != 6 || args[0] != "run") {
      fail("usage: btcpp_harness manifest | run direct|autoremap|model FRAME TREE SCRIPTS MAX");
    }
    const std::string mode = args[1];
    g_frame = args[2];
    // BehaviorTree.CPP 4.10 refuses a bare file name ("cannot make absolute path"), so the
    // tree's path is made absolute first.
    const auto file = std::filesystem::absolute(args[3]);
    readScripts(args[4]);
    const long max_ticks = std::stol(args[5]);
    BT::Tree tree;
    if (mode == "direct") {
      tree = factory.createTreeFromFile(file);
    } else if (mode == "autoremap") {
      factory.registerNodeType<ReportPerson>("ReportPerson");
      factory.registerBehaviorTreeFromFile(file);
      tree = factory.createTreeFromText(kAutoremap);
    } else if (mode == "model") {
      factory.registerNodeType<ReportPerson>("ReportPerson");
      const auto nav = file.parent_path() / (file.stem().string() + ".navigator.xml");
      std::ofstream(nav) << modelNavigator(file.filename().string());
      tree = factory.createTreeFromFile(nav);
    } else {
      fail("unknown mode " + mode);
    }
    auto status = BT::NodeStatus::RUNNING;
    long ticks = 0;
    while (status == BT::NodeStatus::RUNNING && ticks < max_ticks) {
      status = tree.tickExactlyOnce();
      ++ticks;
    }
    std::cout << "status " << BT::toStr(status) << "\n";
    std::cout << "ticks " << ticks << "\n";
  } catch (const std::exception& e) {
    fail(e.what());
  }
  return 0;
}
