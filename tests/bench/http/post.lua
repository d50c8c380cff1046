-- wrk script: POST /jobs with a small geometric scene (each request creates a
-- durable job: the 201 comes after the SQLite commit). SCENE_FILE overrides
-- the body.
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
local f = os.getenv("SCENE_FILE") and io.open(os.getenv("SCENE_FILE"), "r")
if f then
  wrk.body = f:read("*a")
  f:close()
else
  wrk.body = '{"engine":"geometric","label":"bench-post","container":{"shape":"circle","radius":0.1},' ..
    '"fill":{"level":0.3},"material":{"dynamic_angle":60,"static_angle":52},' ..
    '"rotation":{"direction":"cw","revolutions":1},"resolution":{"cells":16},' ..
    '"initial":{"layout":"side_by_side"},"outputs":["efficiency"],"seed":1}'
end
dofile(os.getenv("REPORT_LUA"))
