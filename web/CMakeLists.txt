# The dashboard: `npm run build` (protobuf-es code generated from proto/, a type check, Vite)
# into web/dist, which `ttvision serve` serves (server.web_root). Needs web/node_modules
# (scripts/setup.sh runs `npm ci` from the committed lock file).
find_program(TTV_NPM npm)
if(NOT TTV_NPM)
  message(STATUS "web: npm is missing (run scripts/setup.sh): the dashboard is not built")
  set(TTV_WEB_BUILT OFF PARENT_SCOPE)
  return()
endif()
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/.package-lock.json)
  message(STATUS "web: web/node_modules is missing: run scripts/setup.sh (npm ci in web/) before building")
endif()
set(TTV_WEB_BUILT ON PARENT_SCOPE)

file(GLOB_RECURSE web_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.ts ${CMAKE_CURRENT_SOURCE_DIR}/src/*.css)
list(FILTER web_sources EXCLUDE REGEX "/src/gen/")
file(GLOB proto_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/proto/ttvision/v1/*.proto)
set(web_index ${CMAKE_CURRENT_SOURCE_DIR}/dist/index.html)
add_custom_command(OUTPUT ${web_index}
  COMMAND ${TTV_NPM} run --silent build -- --logLevel warn
  COMMAND ${CMAKE_COMMAND} -E touch ${web_index}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  DEPENDS ${web_sources} ${proto_files} index.html package.json package-lock.json vite.config.ts tsconfig.json scripts/gen.mjs
  COMMENT "web: building the dashboard into web/dist"
  VERBATIM)
add_custom_target(web ALL DEPENDS ${web_index})
