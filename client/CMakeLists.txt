# client/: the client core (client_core, reused by the headless bot and the windowed client)
# and the crane-client program. ENet is included only in cl_net.c.
# The windowed client (client_gfx: GLFW only in win_glfw.c, OpenGL only in gfx_gl.c) is
# built when GLFW 3 and libepoxy are installed (scripts/deps.sh); without them crane-client
# is headless only and says so.
if(TARGET protocol_core)
    add_library(client_core STATIC
        cl_client.c
        cl_events.c
        cl_format.c
        cl_interp.c
        cl_net.c
        cl_ring.c)
    target_include_directories(client_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(client_core PUBLIC protocol_core common_core PRIVATE PkgConfig::ENET)
    crane_target_warnings(client_core)

    pkg_check_modules(GLFW3 IMPORTED_TARGET glfw3)
    pkg_check_modules(EPOXY IMPORTED_TARGET epoxy)
    pkg_check_modules(STB IMPORTED_TARGET stb)
    if(GLFW3_FOUND AND EPOXY_FOUND AND STB_FOUND)
        # Sound: the synthesis on its own (the unit tests link it), the device through
        # OpenAL (snd_openal.c, the only file that includes it) when libopenal-dev is
        # installed, else a silent stand-in (snd_null.c).
        add_library(client_snd STATIC snd_synth.c)
        target_include_directories(client_snd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
        target_link_libraries(client_snd PRIVATE ${MATH_LIBRARY})
        crane_target_warnings(client_snd)
        pkg_check_modules(OPENAL IMPORTED_TARGET openal)
        if(OPENAL_FOUND)
            set(snd_device snd_openal.c)
        else()
            set(snd_device snd_null.c)
            message(STATUS "OpenAL (libopenal-dev) not found: the windowed client is silent")
        endif()
        add_library(client_gfx STATIC
            ${snd_device}
            gfx_camera.c
            gfx_gl.c
            gfx_math.c
            gfx_png.c
            gfx_scene.c
            hud_draw.c
            hud_font.c
            input_map.c
            win_app.c
            win_glfw.c)
        target_include_directories(client_gfx PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
        target_link_libraries(client_gfx PUBLIC client_core client_snd PRIVATE PkgConfig::GLFW3
                              PkgConfig::EPOXY PkgConfig::STB
                              ${MATH_LIBRARY})
        if(OPENAL_FOUND)
            target_link_libraries(client_gfx PRIVATE PkgConfig::OPENAL)
        endif()
        crane_target_warnings(client_gfx)
        set(CRANE_HAVE_GFX ON PARENT_SCOPE)
    else()
        message(STATUS "GLFW 3, libepoxy or libstb not found: crane-client is headless only")
    endif()

    add_executable(crane-client main.c headless.c)
    target_link_libraries(crane-client PRIVATE client_core)
    if(TARGET client_gfx)
        target_link_libraries(crane-client PRIVATE client_gfx)
        target_compile_definitions(crane-client PRIVATE CRANE_HAVE_GFX=1)
    endif()
    crane_target_warnings(crane-client)
endif()
