#include "twomr/protocol/requests.hpp"

#include <gtest/gtest.h>

#include <string>

#include "twomr/protocol/jsonrpc.hpp"

namespace twomr::protocol {
namespace {

// Params as the envelope parser delivers them (so 1e400 arrives as the overflow marker).
json params_of(const std::string& params_text) {
  const auto m = parse_message(R"({"jsonrpc":"2.0","id":1,"method":"x","params":)" + params_text + "}");
  return std::get<Request>(m.entries.at(0)).params;
}

template <class F>
RpcError error_of(F&& f) {
  try {
    f();
  } catch (const RpcError& e) {
    return e;
  }
  ADD_FAILURE() << "no RpcError thrown";
  return RpcError(ErrorCode::internal_error, "none");
}

void expect_invalid(const std::string& field, const RpcError& e) {
  EXPECT_EQ(e.code(), ErrorCode::invalid_params) << e.what();
  EXPECT_EQ(e.data(), field) << e.what();
}

TEST(Methods, NamesRoundTrip) {
  EXPECT_EQ(all_methods().size(), 17u);
  for (Method m : all_methods()) EXPECT_EQ(find_method(method_name(m)), m);
  EXPECT_FALSE(find_method("sim.explode").has_value());
  EXPECT_FALSE(find_method("").has_value());
}

TEST(SimStep, ValidAndEveryWayToGetItWrong) {
  const RequestLimits limits;
  const auto ok = parse_sim_step(params_of(R"({"sim":"s1","dt":0.25})"), limits);
  EXPECT_EQ(ok.sim, "s1");
  EXPECT_EQ(ok.dt_s, 0.25);

  expect_invalid("sim", error_of([&] { parse_sim_step(params_of(R"({"dt":0.25})"), limits); }));
  expect_invalid("sim", error_of([&] { parse_sim_step(params_of(R"({"sim":3,"dt":0.25})"), limits); }));
  expect_invalid("sim", error_of([&] { parse_sim_step(params_of(R"({"sim":"","dt":0.25})"), limits); }));
  expect_invalid("dt", error_of([&] { parse_sim_step(params_of(R"({"sim":"s"})"), limits); }));
  expect_invalid("dt", error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":0})"), limits); }));
  expect_invalid("dt", error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":-0.1})"), limits); }));
  expect_invalid("dt", error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":"0.1"})"), limits); }));
  expect_invalid("dt", error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":null})"), limits); }));
  expect_invalid("dt", error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":1e400})"), limits); }));
  expect_invalid("dt", error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":-1e400})"), limits); }));
  expect_invalid("dtt", error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":1,"dtt":1})"), limits); }));
  expect_invalid("params", error_of([&] { parse_sim_step(params_of(R"(["s",1])"), limits); }));

  const auto over = error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":3601})"), limits); });
  EXPECT_EQ(over.code(), ErrorCode::limit_exceeded);
  EXPECT_EQ(over.data(), "max_step_s");
}

TEST(SimCommand, ExactlyOneInputOfThreeFiniteNumbers) {
  const auto ok = parse_sim_command(params_of(R"({"sim":"s","robot":"r1","voltage":[1,2,3.5],"at":0})"));
  EXPECT_EQ(ok.input, sim::Drive::voltage);
  EXPECT_EQ(ok.value[2], 3.5);
  ASSERT_TRUE(ok.at_s.has_value());
  EXPECT_EQ(*ok.at_s, 0.0);
  EXPECT_FALSE(parse_sim_command(params_of(R"({"sim":"s","robot":"r1","torque":[0,0,0]})")).at_s.has_value());

  expect_invalid("robot", error_of([] { parse_sim_command(params_of(R"({"sim":"s","torque":[0,0,0]})")); }));
  expect_invalid("torque", error_of([] { parse_sim_command(params_of(R"({"sim":"s","robot":"r"})")); }));
  expect_invalid("voltage", error_of([] {
    parse_sim_command(params_of(R"({"sim":"s","robot":"r","torque":[0,0,0],"voltage":[0,0,0]})"));
  }));
  expect_invalid("torque", error_of([] { parse_sim_command(params_of(R"({"sim":"s","robot":"r","torque":[0,0]})")); }));
  expect_invalid("torque", error_of([] { parse_sim_command(params_of(R"({"sim":"s","robot":"r","torque":1})")); }));
  expect_invalid("torque[1]",
                 error_of([] { parse_sim_command(params_of(R"({"sim":"s","robot":"r","torque":[0,"a",0]})")); }));
  expect_invalid("torque[2]",
                 error_of([] { parse_sim_command(params_of(R"({"sim":"s","robot":"r","torque":[0,0,1e999]})")); }));
  expect_invalid("at",
                 error_of([] { parse_sim_command(params_of(R"({"sim":"s","robot":"r","torque":[0,0,0],"at":-1})")); }));
}

// The issue's two examples: the message names the field that was meant.
TEST(Hints, UnknownFieldsNameTheFieldThatWasMeant) {
  const RequestLimits limits;
  const auto t = error_of([] { parse_sim_command(params_of(R"({"sim":"s","robot":"r","torque":[0,0,0],"t":1})")); });
  expect_invalid("t", t);
  EXPECT_EQ(std::string(t.what()),
            "unknown field 't' ('t' is not a field here: did you mean 'at'? sim.command's time is 'at' (s); leave it "
            "out to apply the command now)");

  const auto duration = error_of([&] { parse_sim_step(params_of(R"({"sim":"s","duration":1})"), limits); });
  expect_invalid("dt", duration);
  EXPECT_EQ(std::string(duration.what()),
            "dt is required ('duration' is not a field here: did you mean 'dt'? sim.step advances by dt seconds "
            "(duration is sim.run's))");
  const auto both = error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":1,"duration":1})"), limits); });
  expect_invalid("duration", both);

  // Without an alias the nearest known field is named, and the valid ones listed.
  const auto typo = error_of([] { parse_sim_run(params_of(R"({"sim":"s","untill":2})")); });
  expect_invalid("untill", typo);
  EXPECT_EQ(std::string(typo.what()), "unknown field 'untill' (did you mean 'until'? valid: duration, rate, sim, until)");
  const auto far = error_of([] { parse_sim_state(params_of(R"({"sim":"s","colour":"red"})")); });
  EXPECT_EQ(std::string(far.what()), "unknown field 'colour' (valid: robot, sim)");
}

TEST(Hints, NumbersPrintInTheirShortestForm) {
  RequestLimits limits;
  limits.max_step_s = 0.1;
  const auto over = error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":4000060})"), limits); });
  EXPECT_EQ(std::string(over.what()), "dt 4000060 s is over the limit of 0.1 s per request");
  const auto negative = error_of([&] { parse_sim_step(params_of(R"({"sim":"s","dt":-1e-7})"), limits); });
  EXPECT_EQ(std::string(negative.what()), "dt must be > 0 (got -1e-07)");
}

TEST(Hints, UnknownPresetDriveAndParameterListTheValidOnes) {
  const auto preset = error_of([] { parse_model_describe(params_of(R"({"preset":"moon"})")); });
  EXPECT_EQ(std::string(preset.what()), "unknown preset 'moon' (valid: paper)");
  const auto drive = error_of([] { parse_model_describe(params_of(R"({"drive":"torq"})")); });
  EXPECT_EQ(std::string(drive.what()), "unknown drive 'torq' (did you mean 'torque'? valid: torque, voltage)");
  const auto param = error_of([] { parse_model_describe(params_of(R"({"params":{"mass":1}})")); });
  expect_invalid("params.mass", param);
  EXPECT_EQ(std::string(param.what()),
            "unknown robot parameter 'mass' (valid: Bm, I_max, Iz, Jm, Jw, L, La, N, Ra, V_max, beta_w, beta_x, beta_y, g, k_slip, "
            "kt, m, mu_r, mu_w, rw)");
  RequestLimits limits;
  const auto in_robot = error_of([&] {
    parse_sim_create(params_of(R"({"robots":[{"id":"a","params":{"k_slp":1}}]})"), limits);
  });
  expect_invalid("robots[0].params.k_slp", in_robot);
  EXPECT_EQ(std::string(in_robot.what()).rfind("unknown robot parameter 'k_slp' (did you mean 'k_slip'?", 0), 0u)
      << in_robot.what();
}

// Values are checked once, where the request is read, and the error has the full path of the
// field in the request (here inside scenario.run's scenario).
TEST(Hints, ScenarioValuesAreCheckedAtTheBoundaryWithTheFullPath) {
  const RequestLimits limits;
  const auto solver = error_of([&] {
    parse_scenario_run(params_of(R"({"scenario":{"duration":1,"solver":{"rtol":0},"robots":[{"id":"r"}]}})"), limits);
  });
  expect_invalid("scenario.solver.rtol", solver);
  EXPECT_EQ(std::string(solver.what()), "scenario.solver.rtol must be finite and > 0 (got 0)");
  const auto param = error_of([&] {
    parse_scenario_run(params_of(R"({"scenario":{"duration":1,"robots":[{"id":"r"},{"id":"q","params":{"L":-0.05}}]}})"),
                       limits);
  });
  expect_invalid("scenario.robots[1].params.L", param);
  EXPECT_EQ(std::string(param.what()), "parameter L must be positive (got -0.05)");
  const auto command = error_of([&] {
    parse_scenario_run(params_of(R"({"scenario":{"duration":1,"robots":[{"id":"r","commands":[{"t":-0.5,"torque":[0,0,0]}]}]}})"),
                       limits);
  });
  expect_invalid("scenario.robots[0].commands[0].t", command);
  EXPECT_EQ(std::string(command.what()), "scenario.robots[0].commands[0].t must be >= 0 (got -0.5)");
}

TEST(SimRun, DurationOrUntilAndANonNegativeRate) {
  const auto run = parse_sim_run(params_of(R"({"sim":"s","duration":2,"rate":1})"));
  EXPECT_EQ(run.duration_s, 2.0);
  EXPECT_FALSE(run.until_s.has_value());
  EXPECT_EQ(run.rate, 1.0);
  const auto open = parse_sim_run(params_of(R"({"sim":"s"})"));
  EXPECT_FALSE(open.duration_s || open.until_s);
  EXPECT_EQ(open.rate, 0.0);

  expect_invalid("until", error_of([] { parse_sim_run(params_of(R"({"sim":"s","duration":1,"until":2})")); }));
  expect_invalid("duration", error_of([] { parse_sim_run(params_of(R"({"sim":"s","duration":0})")); }));
  expect_invalid("until", error_of([] { parse_sim_run(params_of(R"({"sim":"s","until":-3})")); }));
  expect_invalid("rate", error_of([] { parse_sim_run(params_of(R"({"sim":"s","rate":-1})")); }));
  expect_invalid("rate", error_of([] { parse_sim_run(params_of(R"({"sim":"s","rate":"fast"})")); }));
}

TEST(SimStateTrajectorySubscribe, OptionalFieldsAndTheirRanges) {
  EXPECT_EQ(parse_sim_state(params_of(R"({"sim":"s","robot":"r2"})")).robot, "r2");
  EXPECT_FALSE(parse_sim_state(params_of(R"({"sim":"s"})")).robot.has_value());
  expect_invalid("robot", error_of([] { parse_sim_state(params_of(R"({"sim":"s","robot":5})")); }));

  const auto t = parse_sim_trajectory(params_of(R"({"sim":"s","since":0.5,"stride":10.0})"));
  EXPECT_EQ(t.since_s, 0.5);
  EXPECT_EQ(t.stride, 10u);
  EXPECT_EQ(parse_sim_trajectory(params_of(R"({"sim":"s"})")).stride, 1u);
  expect_invalid("stride", error_of([] { parse_sim_trajectory(params_of(R"({"sim":"s","stride":0})")); }));
  expect_invalid("stride", error_of([] { parse_sim_trajectory(params_of(R"({"sim":"s","stride":1.5})")); }));
  expect_invalid("stride", error_of([] { parse_sim_trajectory(params_of(R"({"sim":"s","stride":"2"})")); }));
  expect_invalid("since", error_of([] { parse_sim_trajectory(params_of(R"({"sim":"s","since":-0.1})")); }));

  EXPECT_EQ(parse_sim_subscribe(params_of(R"({"sim":"s","every":0.1})")).every_s, 0.1);
  expect_invalid("every", error_of([] { parse_sim_subscribe(params_of(R"({"sim":"s","every":0})")); }));
  expect_invalid("every", error_of([] { parse_sim_subscribe(params_of(R"({"sim":"s"})")); }));
  expect_invalid("subscription", error_of([] { parse_sim_unsubscribe(params_of(R"({})")); }));
}

TEST(SimRender, SizesWindowAndLimits) {
  RequestLimits limits;
  limits.max_image_px = 1024;
  const auto ok = parse_sim_render(params_of(R"({"sim":"s","width":64,"height":32,"robots":["a"],"window":[-1,-1,1,2]})"), limits);
  EXPECT_EQ(ok.size.width_px, 64);
  EXPECT_EQ(ok.size.height_px, 32);
  EXPECT_EQ(ok.window_m->at(3), 2.0);
  const auto defaults = parse_sim_render(params_of(R"({"sim":"s"})"), limits);
  EXPECT_EQ(defaults.size.width_px, 800);
  EXPECT_EQ(defaults.size.height_px, 800);

  expect_invalid("width", error_of([&] { parse_sim_render(params_of(R"({"sim":"s","width":15})"), limits); }));
  expect_invalid("height", error_of([&] { parse_sim_render(params_of(R"({"sim":"s","height":100.5})"), limits); }));
  expect_invalid("window[2]", error_of([&] { parse_sim_render(params_of(R"({"sim":"s","window":[1,0,0,1]})"), limits); }));
  expect_invalid("window", error_of([&] { parse_sim_render(params_of(R"({"sim":"s","window":[1,0,0]})"), limits); }));
  expect_invalid("robots[0]", error_of([&] { parse_sim_render(params_of(R"({"sim":"s","robots":[1]})"), limits); }));
  const auto big = error_of([&] { parse_sim_render(params_of(R"({"sim":"s","width":1025})"), limits); });
  EXPECT_EQ(big.code(), ErrorCode::limit_exceeded);
  EXPECT_EQ(big.data(), "max_image_px");
}

TEST(NoParamsAndAuth, Shapes) {
  EXPECT_NO_THROW(parse_no_params(json::object()));
  EXPECT_NO_THROW(parse_no_params(json::array()));
  expect_invalid("verbose", error_of([] { parse_no_params(params_of(R"({"verbose":true})")); }));
  EXPECT_EQ(parse_auth(params_of(R"({"token":"s3cret"})")).token, "s3cret");
  expect_invalid("token", error_of([] { parse_auth(params_of(R"({"token":1})")); }));
  expect_invalid("token", error_of([] { parse_auth(params_of(R"({})")); }));
}

TEST(ModelDescribe, PresetDriveAndOverrides) {
  const auto defaults = parse_model_describe(json::object());
  EXPECT_EQ(defaults.preset, "paper");
  EXPECT_EQ(defaults.drive, sim::Drive::torque);
  EXPECT_EQ(defaults.resolved.m, sim::preset("paper").m);

  const auto voltage = parse_model_describe(params_of(R"({"drive":"voltage","params":{"m":12}})"));
  EXPECT_EQ(voltage.drive, sim::Drive::voltage);
  EXPECT_EQ(voltage.resolved.m, 12.0);

  expect_invalid("preset", error_of([] { parse_model_describe(params_of(R"({"preset":"moon"})")); }));
  expect_invalid("drive", error_of([] { parse_model_describe(params_of(R"({"drive":"steam"})")); }));
  EXPECT_EQ(error_of([] { parse_model_describe(params_of(R"({"params":{"mass":1}})")); }).code(),
            ErrorCode::invalid_params);
  expect_invalid("params.m", error_of([] { parse_model_describe(params_of(R"({"params":{"m":"x"}})")); }));
  const auto negative = error_of([] { parse_model_describe(params_of(R"({"params":{"m":-1}})")); });
  EXPECT_EQ(negative.code(), ErrorCode::invalid_params);
  EXPECT_NE(negative.data().get<std::string>().find('m'), std::string::npos);
}

TEST(SimCreate, RobotsAreParsedByTheSimAndCountedAgainstTheLimit) {
  RequestLimits limits;
  limits.max_robots = 2;
  const auto ok = parse_sim_create(
      params_of(R"({"name":"two","sample_dt":0.02,"robots":[{"id":"a"},{"id":"b","drive":"voltage","model":"newton-euler","pose":[1,2,0.5]}]})"),
      limits);
  EXPECT_EQ(ok.config.name, "two");
  EXPECT_EQ(ok.config.sample_dt_s, 0.02);
  ASSERT_EQ(ok.config.robots.size(), 2u);
  EXPECT_EQ(ok.config.robots[1].drive, sim::Drive::voltage);
  EXPECT_EQ(ok.config.robots[1].model, sim::ModelKind::newton_euler);
  EXPECT_EQ(ok.config.robots[1].pose[1], 2.0);

  expect_invalid("robots", error_of([&] { parse_sim_create(params_of(R"({})"), limits); }));
  expect_invalid("robots", error_of([&] { parse_sim_create(params_of(R"({"robots":[]})"), limits); }));
  expect_invalid("robots", error_of([&] { parse_sim_create(params_of(R"({"robots":{"id":"a"}})"), limits); }));
  const auto many = error_of([&] { parse_sim_create(params_of(R"({"robots":[{"id":"a"},{"id":"b"},{"id":"c"}]})"), limits); });
  EXPECT_EQ(many.code(), ErrorCode::limit_exceeded);
  EXPECT_EQ(many.data(), "max_robots");

  // Errors inside robot specs come from twomr_sim's parser and name the path.
  const auto bad_param = error_of([&] { parse_sim_create(params_of(R"({"robots":[{"id":"a","params":{"m":-1}}]})"), limits); });
  EXPECT_EQ(bad_param.code(), ErrorCode::invalid_params);
  EXPECT_NE(bad_param.data().get<std::string>().find("robots[0]"), std::string::npos) << bad_param.data();
  const auto overflow = error_of([&] { parse_sim_create(params_of(R"({"robots":[{"id":"a","pose":[0,1e400,0]}]})"), limits); });
  EXPECT_EQ(overflow.code(), ErrorCode::invalid_params);
  EXPECT_NE(overflow.data().get<std::string>().find("robots[0]"), std::string::npos) << overflow.data();
  const auto duplicate = error_of([&] { parse_sim_create(params_of(R"({"robots":[{"id":"a"},{"id":"a"}]})"), limits); });
  EXPECT_EQ(duplicate.code(), ErrorCode::invalid_params);
  const auto dt = error_of([&] { parse_sim_create(params_of(R"({"robots":[{"id":"a"}],"sample_dt":0})"), limits); });
  EXPECT_EQ(dt.code(), ErrorCode::invalid_params);
  EXPECT_NE(dt.data().get<std::string>().find("sample_dt"), std::string::npos) << dt.data();
}

TEST(ScenarioRun, ScenarioRenderAndFlags) {
  RequestLimits limits;
  limits.max_step_s = 10;
  const auto ok = parse_scenario_run(
      params_of(R"({"scenario":{"name":"line","duration":0.5,"robots":[{"id":"r","commands":[{"t":0,"torque":[0,1,-1]}]}]},"render":{"width":64,"height":48},"keep":true})"),
      limits);
  EXPECT_EQ(ok.scenario.duration_s, 0.5);
  EXPECT_EQ(ok.scenario.config.name, "line");
  ASSERT_EQ(ok.scenario.config.robots.at(0).commands.size(), 1u);
  EXPECT_EQ(ok.scenario.config.robots[0].commands[0].value[1], 1.0);
  ASSERT_TRUE(ok.render.has_value());
  EXPECT_EQ(ok.render->height_px, 48);
  EXPECT_TRUE(ok.trajectory);
  EXPECT_TRUE(ok.keep);

  expect_invalid("scenario", error_of([&] { parse_scenario_run(params_of(R"({})"), limits); }));
  expect_invalid("scenario", error_of([&] { parse_scenario_run(params_of(R"({"scenario":"line.json"})"), limits); }));
  const auto long_run = error_of([&] {
    parse_scenario_run(params_of(R"({"scenario":{"duration":11,"robots":[{"id":"r"}]}})"), limits);
  });
  EXPECT_EQ(long_run.code(), ErrorCode::limit_exceeded);
  EXPECT_EQ(long_run.data(), "max_step_s");
  const auto no_duration = error_of([&] { parse_scenario_run(params_of(R"({"scenario":{"robots":[{"id":"r"}]}})"), limits); });
  EXPECT_EQ(no_duration.code(), ErrorCode::invalid_params);
  EXPECT_NE(no_duration.data().get<std::string>().find("scenario"), std::string::npos);
  expect_invalid("render.width", error_of([&] {
    parse_scenario_run(params_of(R"({"scenario":{"duration":1,"robots":[{"id":"r"}]},"render":{"width":8}})"), limits);
  }));
  expect_invalid("keep", error_of([&] {
    parse_scenario_run(params_of(R"({"scenario":{"duration":1,"robots":[{"id":"r"}]},"keep":1})"), limits);
  }));
}

TEST(SimRender, TitleAndWhichSidesWereGiven) {
  const RequestLimits limits;
  const auto both = parse_sim_render(params_of(R"({"sim":"s","width":64,"height":32,"title":"run 3"})"), limits);
  EXPECT_TRUE(both.size.width_given);
  EXPECT_TRUE(both.size.height_given);
  EXPECT_EQ(both.title, "run 3");
  const auto height_only = parse_sim_render(params_of(R"({"sim":"s","height":300})"), limits);
  EXPECT_FALSE(height_only.size.width_given);
  EXPECT_TRUE(height_only.size.height_given);
  EXPECT_FALSE(height_only.title.has_value());
  EXPECT_EQ(parse_sim_render(params_of(R"({"sim":"s","title":""})"), limits).title, "");
  expect_invalid("title", error_of([&] { parse_sim_render(params_of(R"({"sim":"s","title":7})"), limits); }));
  const std::string long_title(1025, 'x');
  expect_invalid("title", error_of([&] { parse_sim_render(params_of(R"({"sim":"s","title":")" + long_title + R"("})"), limits); }));
  const auto run = parse_scenario_run(
      params_of(R"({"scenario":{"duration":1,"robots":[{"id":"r"}]},"render":{"width":300,"title":"caption"}})"), limits);
  ASSERT_TRUE(run.render.has_value());
  EXPECT_TRUE(run.render->width_given);
  EXPECT_FALSE(run.render->height_given);
  EXPECT_EQ(run.render_title, "caption");
  expect_invalid("render.title", error_of([&] {
    parse_scenario_run(params_of(R"({"scenario":{"duration":1,"robots":[{"id":"r"}]},"render":{"title":null}})"), limits);
  }));
}

}  // namespace
}  // namespace twomr::protocol
