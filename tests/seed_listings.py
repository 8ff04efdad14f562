"""The two code listings of the seed document, embedded verbatim for the tests that need
them without the document beside the checkout (test_grammar checks this copy against the
document when it is there)."""

# Copied verbatim from the seed document (Direct3D: from its first `//` line through the
# `// The result is ...` comment block; OpenGL: from its first `//` through glDisable).
SEED_D3D = """//
// Program stage 0 to modulate diffuse.rgb with tex0.rgb
//

pd3dDevice->SetTextureStageState(0, D3DTSS_TEXCOORDINDEX, 0 );
// Can also MODULATE2X here
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_MODULATE );
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG1, D3DTA_TEXTURE );
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG2, D3DTA_DIFFUSE );
pd3dDevice->SetTextureStageState(0, D3DTSS_ALPHAOP, D3DTOP_SELECTARG1);
pd3dDevice->SetTextureStageState(0, D3DTSS_ALPHAARG1, D3DTA_TEXTURE );

//
// Program Stage 1 to pass through the RGB channels. The
// texture coordinates associated with Stage 1 are the
// shifted ones. Invert the alpha channel and
// do a signed add.
//

pd3dDevice->SetTextureStageState(1, D3DTSS_TEXCOORDINDEX, 1 );
pd3dDevice->SetTextureStageState(1, D3DTSS_COLOROP, D3DTOP_SELECTARG2 );
pd3dDevice->SetTextureStageState(1, D3DTSS_COLORARG1, D3DTA_TEXTURE );
pd3dDevice->SetTextureStageState(1, D3DTSS_COLORARG2, D3DTA_CURRENT );
// Can also ADDSIGNED2X here
pd3dDevice->SetTextureStageState(1, D3DTSS_ALPHAOP, D3DTOP_ADDSIGNED);
pd3dDevice->SetTextureStageState(1, D3DTSS_ALPHAARG1,
D3DTA_TEXTURE | D3DTA_COMPLEMENT);
pd3dDevice->SetTextureStageState(1, D3DTSS_ALPHAARG2, D3DTA_CURRENT );

// Use the same texture on both stages
if (pTexture != NULL)
{
pd3dDevice->SetTexture(0, pTexture );
pd3dDevice->SetTexture(1, pTexture );
}

//
// Set up the alpha blender to multiply the alpha channel (monochrome emboss)
// with the src color (lighted texture)
//

pd3dDevice->SetRenderState( D3DRENDERSTATE_ALPHABLENDENABLE, TRUE );
pd3dDevice->SetRenderState( D3DRENDERSTATE_SRCBLEND, D3DBLEND_SRCALPHA );
pd3dDevice->SetRenderState( D3DRENDERSTATE_DESTBLEND, D3DBLEND_ZERO );
pd3dDevice->DrawIndexedPrimitive( D3DPT_TRIANGLELIST,
D3DFVF_XYZ|D3DFVF_NORMAL|D3DFVF_TEX2,
g_pMeshVertices, g_NumVertices,
g_pIndices, g_NumIndices, NULL );
//
// The result is (height - shifted_height) * tex.RGB * diffuse.RGB
//
"""

SEED_GL = """//
// Program a display list to multiply the interpolators
// with the base texture and pass the texel alpha...
//

glNewList(BUMP_STAGE_0,GL_COMPILE);
{
// RGB
glTexEnvf(GL_TEXTURE_ENV,GL_TEXTURE_ENV_MODE,GL_COMBINE_EXT);

glTexEnvf(GL_TEXTURE_ENV,GL_COMBINE_RGB_EXT,GL_MODULATE);
glTexEnvf(GL_TEXTURE_ENV,GL_SOURCE0_RGB_EXT,GL_TEXTURE);
glTexEnvf(GL_TEXTURE_ENV,GL_OPERAND0_RGB_EXT,GL_SRC_COLOR);
glTexEnvf(GL_TEXTURE_ENV,GL_SOURCE1_RGB_EXT,GL_PREVIOUS_EXT);
glTexEnvf(GL_TEXTURE_ENV,GL_OPERAND1_RGB_EXT,GL_SRC_COLOR);

// alpha
glTexEnvf(GL_TEXTURE_ENV,GL_COMBINE_ALPHA_EXT,GL_REPLACE);
glTexEnvf(GL_TEXTURE_ENV,GL_SOURCE0_ALPHA_EXT,GL_TEXTURE);
glTexEnvf(GL_TEXTURE_ENV,GL_OPERAND0_ALPHA_EXT,GL_SRC_ALPHA);

}
glEndList();

//
// Program a display list for texture environment 1
//

glNewList(BUMP_STAGE_1,GL_COMPILE);
{
// RGB
glTexEnvf(GL_TEXTURE_ENV,GL_TEXTURE_ENV_MODE,GL_COMBINE_EXT);
glTexEnvf(GL_TEXTURE_ENV,GL_COMBINE_RGB_EXT,GL_REPLACE);
glTexEnvf(GL_TEXTURE_ENV,GL_SOURCE0_RGB_EXT,GL_PREVIOUS_EXT);
glTexEnvf(GL_TEXTURE_ENV,GL_OPERAND0_RGB_EXT,GL_SRC_COLOR);

// alpha
glTexEnvf(GL_TEXTURE_ENV,GL_COMBINE_ALPHA_EXT,GL_ADD_SIGNED_EXT);
glTexEnvf(GL_TEXTURE_ENV,GL_SOURCE0_ALPHA_EXT,GL_TEXTURE);
glTexEnvf(GL_TEXTURE_ENV,GL_OPERAND0_ALPHA_EXT,GL_ONE_MINUS_SRC_ALPHA);
glTexEnvf(GL_TEXTURE_ENV,GL_SOURCE1_ALPHA_EXT,GL_PREVIOUS_EXT);
glTexEnvf(GL_TEXTURE_ENV,GL_OPERAND1_ALPHA_EXT,GL_SRC_ALPHA);
}
glEndList();



//
// In your draw loop, use the display lists as follows...
//

glActiveTexture(GL_TEXTURE0_ARB);
glEnable(GL_TEXTURE_2D);
glBindTexture(GL_TEXTURE_2D, textureName);
glCallList(BUMP_STAGE_0);

glActiveTexture(GL_TEXTURE1_ARB);
glEnable(GL_TEXTURE_2D);
glBindTexture(GL_TEXTURE_2D, textureName);
glCallList(BUMP_STAGE_1);

glEnable(GL_BLEND);

// src * srcAlpha + 0
glBlendFunc(GL_SRC_ALPHA, GL_ZERO);

DrawBumpedSphere();

glDisable(GL_BLEND);"""
